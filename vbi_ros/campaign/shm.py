"""The reference SHM pipeline on a campaign folder, and its scores against the ground truth.

1. **Identification**: SSI-COV (:mod:`.oma`) on each segment's accelerations gives f1..f_m
   (``shm.modes``); the covariances are pooled over the quiet blocks of ``shm.quiet_block`` s
   (block RMS ≤ ``shm.quiet_ratio`` × the median: passing vehicles dropped); tracked against
   the design model (the bridge at the reference temperature,
   undamaged: frequencies and mode shapes at the sensors), the only model the pipeline knows.
2. **Temperature compensation** (``shm.compensation``):

   * ``regression`` (default): on the training period (segments with mid-time before
     ``shm.training_days``, every mode found), each frequency is regressed on the *measured*
     temperature, f_k ≈ b0 + b1·T + b2·min(T − T_knee, 0) (the knee term only if the training
     data have at least 5 segments below ``shm.freezing_knee``; a plain linear fit otherwise):
     the static regression models of Peeters & De Roeck (2001) and H. Sohn, "Effects of
     environmental and operational variability on structural health monitoring", Phil. Trans.
     R. Soc. A 365 (2007) 539–560. Residuals e_k = (f_k − f̂_k)/f̂_k, p = modes variables.
   * ``pca``: output-only, no temperature read (:mod:`.pca`; Yan, Kerschen, De Boe & Golinval,
     MSSP 19 (2005) 847–864): principal components of the training frequencies, the first
     ``shm.pca_components`` = k removed as the environment; the novelty variables are the p − k
     minor scores (their training mean is zero, their covariance diag(λ_r)).
3. **Novelty**: Hotelling's T² of the p novelty variables (p − k with PCA) against their
   training mean and covariance, T² = (e − ē)ᵀ S⁻¹ (e − ē) (K. Worden, G. Manson, N.R.J.
   Fieller, "Damage detection using outlier analysis", J. Sound Vib. 229 (2000) 647–667).
   Control limit for a new observation (phase II, n training segments, p variables):
   UCL = p(n + 1)(n − 1)/(n(n − p)) · F_{1−α}(p, n − p). An **alarm** is raised at a segment
   when T² > UCL at ``shm.consecutive`` evaluated segments in a row ending there.

Scores (:func:`score_campaign`): tracking error of each mode against the true FE frequencies
of the segment (bias, RMS and max of the relative error, share of segments where it was found);
before the damage onset (after training): the share of segments above the UCL and the alarms
(false alarms); after the onset: the first alarm, the detection delay [h] and the damage level
then; and the smallest detectable damage: the smallest level δ of the campaign's first damage
entry (zone EI loss, support spring loss or crack depth ratio) whose frequency shifts (design
model, FE) put the mean residual on the control limit, T²(s(δ)) = UCL.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import scipy.stats
from numpy.typing import NDArray

from vbi_ros.campaign.damage import DamageGrowth, GrowthLaw
from vbi_ros.campaign.oma import ModeEstimate, ssi_cov, track_modes
from vbi_ros.campaign.pca import PcaModel, fit_pca
from vbi_ros.campaign.run import MANIFEST
from vbi_ros.campaign.segment import (
    FORMAT_SUFFIX,
    apply_damage,
    nominal_beam,
    read_segment,
    segment_index,
    segment_path,
)
from vbi_ros.campaign.spec import (
    SHM_IDENTIFICATION_EXCLUDE,
    Campaign,
    CampaignError,
    ShmFields,
    parse_campaign,
    with_overrides,
)
from vbi_ros.core.beam import BeamModel, build_beam
from vbi_ros.io.atomic import write_json_atomic

FloatArray = NDArray[np.float64]
IDENTIFIED = "identified.json"
TRIM_QUANTILE = 0.999
TRIM_PASSES = 3
TRIM_MAD = 4.0
"""Training outliers: segments with a residual beyond TRIM_MAD robust standard deviations of
any mode, then those whose T² exceeds the χ²_p quantile TRIM_QUANTILE, are dropped from the
training set and the fit repeated (at most TRIM_PASSES times)."""
SCORES = "scores.json"


def load_folder(folder: Path) -> Campaign:
    """The campaign of a campaign folder (from its manifest)."""
    manifest = folder / MANIFEST
    if not manifest.is_file():
        raise CampaignError(f"{folder}: not a campaign folder (no {MANIFEST}; make one with vbi-ros campaign)")
    doc = json.loads(manifest.read_text(encoding="utf-8"))
    camp = parse_campaign(doc["text"], Path(doc["base_dir"]), doc["source"])
    formats = doc.get("formats")  # the formats written (vbi-ros campaign --format may differ from the text)
    if isinstance(formats, list) and formats and formats != list(camp.model.output.formats):
        camp = with_overrides(camp, output__formats=formats)
    return camp


def segment_files(camp: Campaign, folder: Path) -> list[Path]:
    """The segments the pipeline reads: the .npz files, else the .parquet files, else the bags."""
    formats = camp.model.output.formats
    fmt = next(f for f in ("npz", "parquet", "bag") if f in formats)
    found = [p for p in (folder / "segments").glob("seg_*" + FORMAT_SUFFIX[fmt])
             if (i := segment_index(p)) is not None and p == segment_path(folder, i, fmt)
             and (p.is_dir() if fmt == "bag" else p.is_file())]
    return sorted(found)


def _shm_key(camp: Campaign) -> str:
    shm = camp.model.shm.model_dump_json(exclude=set(SHM_IDENTIFICATION_EXCLUDE))
    return hashlib.sha256((camp.fingerprint() + shm).encode()).hexdigest()[:16]


def identify_segment(beam: BeamModel, acc: FloatArray, fs: float, acc_x: FloatArray,
                     m: ShmFields) -> list[ModeEstimate]:
    """Step 1 of the pipeline on one record: SSI-COV of the accelerations ``acc`` (l, N)
    [m/s²] at ``fs`` [Hz] from sensors at ``acc_x`` [m], modes tracked against the design
    model ``beam`` (its first ``m.modes`` frequencies and shapes at the nearest nodes)."""
    nodes = np.array([int(np.argmin(np.abs(beam.node_x - x))) for x in acc_x])
    ref_shapes = beam.modes_full[2 * nodes][:, :m.modes]
    diagram = ssi_cov(acc, fs, m.block_rows, m.max_order, quiet_ratio=m.quiet_ratio, quiet_block_s=m.quiet_block)
    return track_modes(diagram, beam.frequencies_hz[:m.modes], ref_shapes, band=m.search_band)


def identify_folder(camp: Campaign, folder: Path) -> list[dict[str, Any]]:
    """Identification rows of every segment (cached in ``DIR/shm/identified.json``)."""
    out_dir = folder / "shm"
    out_dir.mkdir(exist_ok=True)
    cache_path = out_dir / IDENTIFIED
    key = _shm_key(camp)
    cache: dict[str, Any] = {}
    if cache_path.is_file():
        doc = json.loads(cache_path.read_text(encoding="utf-8"))
        if doc.get("key") == key:
            cache = doc["rows"]
    beam = nominal_beam(camp)
    m = camp.model.shm
    rows: list[dict[str, Any]] = []
    changed = False
    for path in segment_files(camp, folder):
        name = path.stem
        if name in cache:
            rows.append(cache[name])
            continue
        seg = read_segment(path)
        est = identify_segment(beam, seg.acc, seg.fs, seg.acc_x, m)
        t = seg.truth
        row = {
            "index": seg.index, "start": t["start"], "mid_day": t["mid_day"],
            "temperature_measured": seg.temperature, "temperature": t["temperature"],
            "frequencies_hz": [e.frequency for e in est], "damping": [e.damping for e in est],
            "mac": [e.mac for e in est], "count": [e.count for e in est],
            "true_frequencies_hz": t["true_frequencies_hz"][:m.modes],
            "damage_levels": t["damage_levels"], "e_factor": t["e_factor"], "vehicles": t["vehicles"],
        }
        cache[name] = row
        rows.append(row)
        changed = True
    if changed:
        write_json_atomic(cache_path, {"key": key, "rows": cache})
    rows.sort(key=lambda r: int(r["index"]))
    return rows


def _design(t: FloatArray, knee: float | None) -> FloatArray:
    cols = [np.ones_like(t), t]
    if knee is not None:
        cols.append(np.minimum(t - knee, 0.0))
    return np.stack(cols, axis=1)


def ucl_hotelling(p: int, n: int, alpha: float) -> float:
    """Phase II control limit of Hotelling's T² for a new observation of ``p`` variables
    against ``n`` training observations at false-alarm rate ``alpha`` (module docstring)."""
    return p * (n + 1) * (n - 1) / (n * (n - p)) * float(scipy.stats.f.ppf(1 - alpha, p, n - p))


def novelty(camp: Campaign, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Compensation (``shm.compensation``: regression or PCA) and Hotelling T² of every row
    (module docstring). ``metric`` M: T² of a mean residual shift s is sᵀ M s."""
    m = camp.model.shm
    f = np.array([r["frequencies_hz"] for r in rows], dtype=float).reshape(len(rows), m.modes)
    temp = np.array([r["temperature_measured"] for r in rows], dtype=float)
    day = np.array([r["mid_day"] for r in rows], dtype=float)
    ok = np.all(np.isfinite(f), axis=1)
    train = ok & (day < m.training_days)
    n = int(train.sum())
    p = m.modes
    if n < p + 5:
        raise CampaignError(f"shm.training_days = {m.training_days:g}: only {n} training segments with "
                            f"every mode identified; need at least {p + 5}")
    fit = _pca_novelty(f, ok, train, m.pca_components) if m.compensation == "pca" else \
        _regression_novelty(f, temp, ok, train, m.freezing_knee)
    t2 = fit["t2"]
    n = fit["n_train"]
    ucl = ucl_hotelling(fit["dims"], n, m.alpha)
    above = np.where(ok, t2 > ucl, False)
    alarm = np.zeros(len(rows), dtype=bool)
    run = 0
    for i in range(len(rows)):
        if not ok[i]:
            continue  # a missing estimate neither breaks nor extends a run
        run = run + 1 if above[i] else 0
        alarm[i] = run >= m.consecutive
    return dict(fit, ucl=ucl, above=above, alarm=alarm, ok=ok, compensation=m.compensation)


def _robust_screen(r0: FloatArray, train: NDArray[np.bool_], p: int) -> tuple[NDArray[np.bool_], int]:
    """Robust first pass (masking: one gross outlier inflates the covariance that should expose
    it): the training residuals ``r0`` further than TRIM_MAD robust standard deviations
    (1.4826·MAD) from their median in any mode are dropped before the classical fit."""
    med = np.median(r0, axis=0)
    mad = 1.4826 * np.median(np.abs(r0 - med), axis=0)
    far = np.any(np.abs(r0 - med) > TRIM_MAD * np.maximum(mad, 1e-12), axis=1)
    if int((~far).sum()) >= p + 5:
        idx = np.flatnonzero(train)
        train = train.copy()
        train[idx[far]] = False
        return train, int(far.sum())
    return train, 0


_Model = TypeVar("_Model")


def _trim_outliers(fit: Callable[[NDArray[np.bool_]], tuple[_Model, FloatArray]], train: NDArray[np.bool_],
                   trimmed: int, chi: float, p: int) -> tuple[_Model, FloatArray, NDArray[np.bool_], int]:
    """Refit without the training segments whose T² is above ``chi``, at most ``TRIM_PASSES``
    times and never below p + 5 segments; (model, T², training mask, segments trimmed), the
    model always fitted on the final mask. ``fit(train)`` gives (model, T² of every row)."""
    for _ in range(TRIM_PASSES + 1):
        model, t2 = fit(train)
        outliers = train & (t2 > chi)
        if not outliers.any() or int((train & ~outliers).sum()) < p + 5:
            return model, t2, train, trimmed
        train = train & ~outliers
        trimmed += int(outliers.sum())
    model, t2 = fit(train)  # the last pass trimmed
    return model, t2, train, trimmed


def _regression_novelty(f: FloatArray, temp: FloatArray, ok: NDArray[np.bool_], train: NDArray[np.bool_],
                        freezing_knee: float | None) -> dict[str, Any]:
    """Regression on the measured temperature, T² of the relative residuals (module docstring)."""
    p = f.shape[1]
    knee = freezing_knee  # used if at least 5 training segments lie below it (module docstring)
    if knee is not None and int((temp[train] < knee).sum()) < 5:
        knee = None
    x_all = _design(temp, knee)
    chi = float(scipy.stats.chi2.ppf(TRIM_QUANTILE, p))
    coef = np.linalg.lstsq(x_all[train], f[train], rcond=None)[0]
    train, trimmed = _robust_screen((f - x_all @ coef)[train], train, p)

    def fit(train: NDArray[np.bool_]) -> tuple[tuple[Any, ...], FloatArray]:
        coef = np.linalg.lstsq(x_all[train], f[train], rcond=None)[0]
        pred = x_all @ coef
        resid = (f - pred) / pred
        mean = resid[train].mean(axis=0)
        cov = np.cov(resid[train], rowvar=False).reshape(p, p)
        d = resid - mean
        t2 = np.where(ok, np.einsum("ij,jk,ik->i", np.nan_to_num(d), np.linalg.inv(cov), np.nan_to_num(d)),
                      np.nan)
        return (coef, pred, resid, mean, cov), t2

    (coef, pred, resid, mean, cov), t2, train, trimmed = _trim_outliers(fit, train, trimmed, chi, p)
    return {"t2": t2, "trimmed": trimmed, "train": train, "coef": coef, "knee": knee, "resid": resid,
            "cov": cov, "mean": mean, "n_train": int(train.sum()), "pred": pred, "dims": p,
            "metric": np.linalg.inv(cov), "pca": None}


def _pca_novelty(f: FloatArray, ok: NDArray[np.bool_], train: NDArray[np.bool_], k: int) -> dict[str, Any]:
    """PCA compensation (:mod:`.pca`: the first ``k`` components removed), T² of the minor
    scores; outliers trimmed as for the regression, with p − k degrees of freedom."""
    p = f.shape[1]
    dims = p - k
    chi = float(scipy.stats.chi2.ppf(TRIM_QUANTILE, dims))

    def apply(model: PcaModel) -> tuple[FloatArray, FloatArray]:
        pred = np.full_like(f, np.nan)
        t2 = np.full(f.shape[0], np.nan)
        pred[ok] = model.environmental(f[ok])
        t2[ok] = model.t2(f[ok])
        return pred, t2

    def fit(train: NDArray[np.bool_]) -> tuple[tuple[PcaModel, FloatArray], FloatArray]:
        model = fit_pca(f[train], k)
        pred, t2 = apply(model)
        return (model, pred), t2

    pred = apply(fit_pca(f[train], k))[0]
    train, trimmed = _robust_screen(((f - pred) / pred)[train], train, p)
    (model, pred), t2, train, trimmed = _trim_outliers(fit, train, trimmed, chi, p)
    lam = model.variances[k:]
    return {"t2": t2, "trimmed": trimmed, "train": train, "coef": None, "knee": None,
            "resid": (f - pred) / pred, "cov": np.diag(lam), "mean": np.zeros(dims),
            "n_train": int(train.sum()), "pred": pred, "dims": dims, "metric": model.metric, "pca": model}


def smallest_detectable(camp: Campaign, nov: dict[str, Any]) -> dict[str, Any]:
    """Smallest level of the first damage entry (or a global loss) with T²(s(δ)) ≥ UCL: the
    EI loss of a zone, the loss of a support's spring, or a crack's depth ratio a/h."""
    base = nominal_beam(camp)
    p = camp.model.shm.modes
    f0 = base.frequencies_hz[:p]
    template = camp.damage[0] if camp.damage else DamageGrowth(0.0, 0.0, x=None)
    inv = nov["metric"]
    zone = {"x": template.x, "length": template.length}
    for level in np.arange(0.005, 0.9001, 0.005):
        entry = replace(template, fraction=float(level), onset_day=0.0, law=GrowthLaw.STEP)
        beam = build_beam(apply_damage(base.spec, (entry,), 1.0, base.node_x)[0])
        s = beam.frequencies_hz[:p] / f0 - 1.0
        if float(s @ inv @ s) >= nov["ucl"]:
            return {"level": float(level), "relative_shifts": [float(v) for v in s],
                    "zone": zone, "type": template.type_name}
    return {"level": None, "relative_shifts": None, "zone": zone, "type": template.type_name}


def score_campaign(camp: Campaign, folder: Path, write: bool = True) -> dict[str, Any]:
    """Every score of the module docstring; written to ``DIR/shm/scores.json``."""
    rows = identify_folder(camp, folder)
    if not rows:
        raise CampaignError(f"{folder}: no segments (run vbi-ros campaign first)")
    nov = novelty(camp, rows)
    m = camp.model.shm
    p = m.modes
    f = np.array([r["frequencies_hz"] for r in rows], dtype=float)
    ft = np.array([r["true_frequencies_hz"] for r in rows], dtype=float)
    rel = (f - ft) / ft
    tracking = []
    for k in range(p):
        e = rel[:, k][np.isfinite(rel[:, k])]
        tracking.append({
            "mode": k + 1, "found": float(e.size / len(rows)),
            "bias_pct": float(100 * e.mean()) if e.size else None,
            "rms_pct": float(100 * np.sqrt(np.mean(e * e))) if e.size else None,
            "max_abs_pct": float(100 * np.abs(e).max()) if e.size else None,
            "mean_abs_hz": float(np.nanmean(np.abs(f[:, k] - ft[:, k]))) if e.size else None,
        })
    day = np.array([r["mid_day"] for r in rows])
    onset = camp.onset_day
    # The healthy test period starts after the training period: a training segment trimmed as
    # an outlier is neither trained on nor scored.
    healthy_test = (day >= camp.model.shm.training_days) & nov["ok"] & (
        (day < onset) if onset is not None else True)
    n_h = int(healthy_test.sum())
    false_alarms = [int(rows[i]["index"]) for i in np.flatnonzero(healthy_test & nov["alarm"])]
    detection: dict[str, Any] = {"onset_day": onset}
    if onset is not None:
        after = np.flatnonzero((day >= onset) & nov["alarm"])
        if after.size:
            i = int(after[0])
            detection.update({
                "detected": True, "segment": int(rows[i]["index"]), "start": rows[i]["start"],
                "delay_hours": float((day[i] - onset) * 24.0),
                "damage_level_at_detection": [float(x) for x in rows[i]["damage_levels"]],
            })
        else:
            detection["detected"] = False
        damaged = (day >= onset) & nov["ok"]
        detection["share_above_ucl_after_onset"] = float(nov["above"][damaged].mean()) if damaged.any() else None
    scores = {
        "campaign": camp.name,
        "segments": len(rows),
        "training": {"days": m.training_days, "segments": nov["n_train"], "trimmed": nov["trimmed"],
                     "compensation": m.compensation, "knee": nov["knee"],
                     "regression": None if nov["coef"] is None else [[float(c) for c in col] for col in nov["coef"].T],
                     "pca": _pca_summary(nov["pca"])},
        "tracking": tracking,
        "control": {"ucl": float(nov["ucl"]), "alpha": m.alpha, "consecutive": m.consecutive},
        "false_alarms": {
            "healthy_test_segments": n_h,
            "share_above_ucl": float(nov["above"][healthy_test].mean()) if n_h else None,
            "alarm_segments": false_alarms,
            "false_alarm_rate": float(len(false_alarms) / n_h) if n_h else None,
        },
        "detection": detection,
        "smallest_detectable_damage": smallest_detectable(camp, nov),
    }
    if write:
        write_json_atomic(folder / "shm" / SCORES, scores)
        write_json_atomic(folder / "shm" / "novelty.json", {
            "index": [int(r["index"]) for r in rows], "mid_day": day.tolist(),
            "t2": [None if not math.isfinite(x) else float(x) for x in nov["t2"]],
            "alarm": nov["alarm"].tolist(), "train": nov["train"].tolist(), "ucl": float(nov["ucl"])})
    return scores


def _pca_summary(model: PcaModel | None) -> dict[str, Any] | None:
    if model is None:
        return None
    return {"components_removed": model.k, "explained_variance": [float(v) for v in model.explained],
            "mean_frequencies_hz": [float(v) for v in model.scale],
            "directions": [[float(v) for v in col] for col in model.directions.T]}


def compensation_line(training: dict[str, Any]) -> str:
    """Which temperature compensation a score used, in one line."""
    pca = training.get("pca")
    if training.get("compensation") == "pca" and pca is not None:
        k = pca["components_removed"]
        share = 100 * sum(pca["explained_variance"][:k])
        left = len(pca["explained_variance"]) - k
        return (f"  compensation: PCA of the frequencies (output-only, Yan et al. 2005): first {k} "
                f"component{'s' if k > 1 else ''} removed ({share:.1f} % of the training variance), "
                f"T² of the {left} left")
    knee = training.get("knee")
    return ("  compensation: regression on the measured temperature, "
            + (f"bilinear (knee at {knee:g} °C)" if knee is not None else "linear"))


def summary_lines(s: dict[str, Any]) -> list[str]:
    """Human-readable lines of :func:`score_campaign`'s result."""
    lines = [f"{s['campaign']}: {s['segments']} segments, training {s['training']['segments']} "
             f"({s['training']['trimmed']} outliers trimmed) "
             f"(first {s['training']['days']:g} days), UCL {s['control']['ucl']:.2f} "
             f"(alpha {s['control']['alpha']:g}, {s['control']['consecutive']} in a row)",
             compensation_line(s["training"])]
    for t in s["tracking"]:
        if t["bias_pct"] is None:
            lines.append(f"  f{t['mode']}: never identified")
        else:
            lines.append(f"  f{t['mode']}: found {100 * t['found']:.0f} %, error vs true FE frequency: bias "
                         f"{t['bias_pct']:+.3f} %, RMS {t['rms_pct']:.3f} %, max {t['max_abs_pct']:.3f} %")
    fa = s["false_alarms"]
    if fa["healthy_test_segments"]:
        lines.append(f"  healthy test period: {fa['healthy_test_segments']} segments, "
                     f"{100 * fa['share_above_ucl']:.1f} % above UCL, {len(fa['alarm_segments'])} alarms "
                     f"(false-alarm rate {100 * fa['false_alarm_rate']:.1f} %)")
    d = s["detection"]
    if d.get("onset_day") is not None:
        if d.get("detected"):
            lines.append(f"  damage onset day {d['onset_day']:g}: detected at segment {d['segment']} "
                         f"({d['start']}), delay {d['delay_hours']:.1f} h, damage level "
                         f"{d['damage_level_at_detection']}")
        else:
            lines.append(f"  damage onset day {d['onset_day']:g}: not detected")
    sd = s["smallest_detectable_damage"]
    if sd["level"] is not None:
        what = {"crack": "crack depth ratio a/h at x = {x}",
                "support_degradation": "loss of the spring of the support at x = {x}",
                }.get(sd.get("type", ""), "stiffness loss in the zone {zone}")
        lines.append(f"  smallest detectable damage (mean residual on the UCL): {100 * sd['level']:.1f} % "
                     + what.format(x=sd["zone"]["x"], zone=sd["zone"]))
    return lines
