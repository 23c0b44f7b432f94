"""Python API of ``vbi-ros score``: score a RESULTS document against a GROUND_TRUTH document."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from vbi_ros.errors import VbiError
from vbi_ros.scoring.bwim import score_bwim
from vbi_ros.scoring.cost323 import Conditions
from vbi_ros.scoring.driveby import detectability, estimates, score_driveby


def load_json(path: str | Path, what: str) -> Any:
    p = Path(path)
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise VbiError(f"{p}: no such {what} file") from None
    except json.JSONDecodeError as exc:
        raise VbiError(f"{p}: not a JSON {what} file ({exc.msg} at line {exc.lineno})") from None


def results_of(doc: Any) -> list[dict[str, Any]]:
    """The result list of a RESULTS document (or a bare list)."""
    if isinstance(doc, dict):
        doc = doc.get("results", [])
    if not isinstance(doc, list):
        raise VbiError("results: expected a list of results or {\"results\": [...]}")
    return [r for r in doc if isinstance(r, dict)]


def score(results: Any, ground_truth: Any, *, damaged_results: Any = None, damaged_truth: Any = None,
          include_multiple: bool = False, conditions: Conditions = Conditions()) -> dict[str, Any]:
    """Scores of every kind of result present (``bwim``, ``driveby``); with
    ``damaged_results`` the drive-by stiffness-loss detectability (healthy = ``results``)."""
    res = results_of(results)
    out: dict[str, Any] = {"format": "vbi_ros.scores/1"}
    if any(r.get("kind") == "bwim" for r in res):
        out["bwim"] = score_bwim(res, ground_truth, include_multiple=include_multiple, conditions=conditions)
    if any(r.get("kind") == "driveby" for r in res):
        out["driveby"] = score_driveby(res, ground_truth)
    if damaged_results is not None:
        dres = results_of(damaged_results)
        out["driveby_damaged"] = score_driveby(dres, damaged_truth if damaged_truth is not None else ground_truth)
        out["detectability"] = detectability(estimates(res), estimates(dres))
    if len(out) == 1:
        raise VbiError("results: no 'bwim' or 'driveby' results to score")
    return out


def summary_lines(scores: dict[str, Any]) -> list[str]:
    """A short human-readable summary."""
    lines = []
    b = scores.get("bwim")
    if b:
        lines.append(f"BWIM: {b['heavy_vehicles_in_truth']} vehicles > 3.5 t in the truth; counts {b['counts']}; "
                     f"statuses {b['statuses']}")
        for name, st in b["statistics_percent"].items():
            if st.get("n"):
                lines.append(f"  {name:15s} n={st['n']:4d} mean={st['mean']:+7.2f}% std={st['std']:6.2f}% "
                             f"max|e|={st['max_abs']:6.2f}%")
        cc = b["cost323"]
        crit = {c["criterion"]: c["class"] for c in cc["criteria"]}
        lines.append(f"  COST 323 class {cc['class']} (conditions {cc['test_conditions']}-{cc['environment']}, "
                     f"pi_inf {cc['pi_infinity']:.3f}, {cc['confidence']:.0%} confidence; per criterion {crit})")
    for key in ("driveby", "driveby_damaged"):
        d = scores.get(key)
        if d:
            s = d["summary"]
            if s.get("n"):
                lines.append(f"{key}: f1 true {d['true_f1_hz']:.4g} Hz, n={s['n']}, mean error "
                             f"{s['mean_error_percent']:+.2f}%, max |error| {s['max_abs_error_percent']:.2f}%, "
                             f"{s['within_resolution']} within 1/T")
            else:
                lines.append(f"{key}: {len(d['passes'])} passes, no truth or no estimates")
    det = scores.get("detectability")
    if det:
        if "shift_hz" in det:
            lines.append(f"stiffness loss: shift {det['shift_hz']:+.4f} Hz ({det['shift_percent']:+.2f}%), "
                         f"p = {det['p_value']:.3g}, detectable: {det['detectable']}")
        else:
            lines.append(f"stiffness loss: {det.get('reason')}")
    return lines


__all__ = ["load_json", "results_of", "score", "summary_lines"]
