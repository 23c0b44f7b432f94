"""Score drive-by results (``kind == "driveby"``): frequency errors and damage detectability.

Truth: the bridge's actual first frequency, ``ground_truth["bridge"]["frequencies_hz"][0]`` (or
``f1_hz``), or an explicit ``true_f1``. Per pass: error [%] = (f1 − f1_true)/f1_true·100 and whether
the truth lies within ±resolution (1/T) of the estimate. Only ``status: ok`` passes enter the
summary; the others (``band_edge``: the estimate is at the edge of the search band;
``no_data``, ``incomplete``, ``ambiguous``) are counted as failures.

**Stiffness-loss detectability** (healthy vs damaged passes): Welch's t-test on the two sets of
f1 estimates; detectable when the two-sided p-value < ``alpha`` (0.05) *and* the mean shift is
negative (a loss of stiffness lowers f1). Also reported: the shift, its standard error, the
shift in units of the pooled standard deviation, and the number of passes per state that would
make the observed shift significant at the same level (normal approximation,
n ≈ 2·(z₁₋α/₂ + z₀.₈)²·σ²/Δ², 80 % power).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from scipy import stats


def true_f1(ground_truth: Any) -> float | None:
    if isinstance(ground_truth, Mapping):
        bridge = ground_truth.get("bridge", {})
        if isinstance(bridge, Mapping):
            if bridge.get("f1_hz") is not None:
                return float(bridge["f1_hz"])
            freqs = bridge.get("frequencies_hz")
            if freqs:
                return float(freqs[0])
    return None


def estimates(results: Sequence[Mapping[str, Any]], key: str = "f1_hz") -> list[float]:
    return [float(r[key]) for r in results
            if r.get("kind") == "driveby" and r.get("status") == "ok" and r.get(key) is not None]


def score_driveby(results: Sequence[Mapping[str, Any]], ground_truth: Any = None, *,
                  f1: float | None = None) -> dict[str, Any]:
    """Per-pass and summary errors of the first-frequency estimates."""
    truth = f1 if f1 is not None else true_f1(ground_truth)
    passes = []
    for r in results:
        if r.get("kind") != "driveby":
            continue
        entry: dict[str, Any] = {"vehicle": r.get("vehicle"), "status": r.get("status"), "speed": r.get("speed"),
                                 "f1_hz": r.get("f1_hz"), "resolution_hz": r.get("resolution_hz")}
        if truth and r.get("f1_hz") is not None:
            entry["error_percent"] = (float(r["f1_hz"]) - truth) / truth * 100.0
            for sig in ("axle", "body", "contact"):
                v = r.get(f"f1_{sig}_hz")
                entry[f"error_{sig}_percent"] = (float(v) - truth) / truth * 100.0 if v is not None else None
            if r.get("resolution_hz") is not None:
                entry["within_resolution"] = abs(float(r["f1_hz"]) - truth) <= float(r["resolution_hz"])
        passes.append(entry)
    # only status "ok" estimates are scored; the others (band_edge, no_data, incomplete,
    # ambiguous) are failures, counted
    errs = np.array([p["error_percent"] for p in passes if "error_percent" in p and p.get("status") == "ok"])
    statuses: dict[str, int] = {}
    for p in passes:
        statuses[str(p.get("status"))] = statuses.get(str(p.get("status")), 0) + 1
    summary: dict[str, Any] = {"n": int(errs.size), "passes": len(passes), "statuses": statuses,
                               "failed": len(passes) - int(errs.size)}
    if errs.size:
        summary |= {"mean_error_percent": float(errs.mean()), "max_abs_error_percent": float(np.abs(errs).max()),
                    "rms_error_percent": float(np.sqrt(np.mean(errs**2))),
                    "within_resolution": int(sum(bool(p.get("within_resolution")) for p in passes
                                                 if p.get("status") == "ok"))}
    return {"kind": "driveby", "true_f1_hz": truth, "summary": summary, "passes": passes}


def detectability(healthy: Sequence[float], damaged: Sequence[float], alpha: float = 0.05) -> dict[str, Any]:
    """Can the f1 estimates of ``damaged`` passes be told from ``healthy`` ones (see the module
    docstring)?"""
    h = np.asarray(healthy, dtype=np.float64)
    d = np.asarray(damaged, dtype=np.float64)
    out: dict[str, Any] = {"n_healthy": int(h.size), "n_damaged": int(d.size), "alpha": alpha}
    if h.size < 2 or d.size < 2:
        out |= {"detectable": False, "reason": "need at least two passes per state"}
        return out
    shift = float(d.mean() - h.mean())
    se = math.sqrt(h.var(ddof=1) / h.size + d.var(ddof=1) / d.size)
    pooled = math.sqrt(0.5 * (h.var(ddof=1) + d.var(ddof=1)))
    if se == 0:
        p = 0.0 if shift != 0 else 1.0
    else:
        p = float(stats.ttest_ind(d, h, equal_var=False).pvalue)
    z = stats.norm.ppf(1 - alpha / 2) + stats.norm.ppf(0.8)
    needed = math.ceil(2 * z**2 * pooled**2 / shift**2) if shift != 0 else None
    out |= {"mean_healthy_hz": float(h.mean()), "mean_damaged_hz": float(d.mean()), "shift_hz": shift,
            "shift_percent": shift / float(h.mean()) * 100.0, "standard_error_hz": se,
            "shift_in_pooled_std": shift / pooled if pooled > 0 else None, "p_value": p,
            "detectable": bool(p < alpha and shift < 0), "passes_needed_per_state": needed}
    return out


__all__ = ["detectability", "estimates", "score_driveby", "true_f1"]
