"""Scalar ground truth of one sweep run: the ``truth.`` columns of ``runs.parquet``.

Flat keys: ``truth.duration_s`` [s], the bridge's Young's modulus [Pa] and first frequency
[Hz], and per vehicle ``truth.vehicles[i].<key>``: name, model, direction (+1 / −1), speed
[m/s], gross weight and static axle loads [N], axle spacing [m], arrival time at the bridge
[s] and wheel lift-off (first time [s], NaN: never; total duration [s]).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from vbi_ros.core.liftoff import detect_liftoff
from vbi_ros.core.simulate import SimulationConfig, VehicleEntry
from vbi_ros.core.stepper import StepBatch
from vbi_ros.sweep.resolve import ResolvedRun
from vbi_ros.sweep.samples import END_SLACK


def _arrival(entry: VehicleEntry, length: float) -> float:
    """Time [s] the front wheel reaches the bridge end it enters by (its start time when it
    starts on the bridge or beyond)."""
    m = entry.motion
    d = int(m.direction)
    x = 0.0 if d > 0 else length
    try:
        return float(m.time_at_position(x)) if (x - m.start_x) * d >= 0 else float(m.t_start)
    except ValueError:
        return float(m.t_start)


def ground_truth(config: SimulationConfig, run: ResolvedRun, duration: float) -> dict[str, Any]:
    """Scalar ground truth of a run (flat keys, the ``truth.`` columns of ``runs.parquet``)."""
    beam = config.beam
    truth: dict[str, Any] = {
        "truth.duration_s": duration,
        "truth.bridge.youngs_modulus": float(beam.spec.youngs_modulus),
        "truth.bridge.f1_hz": float(beam.frequencies_hz[0]),
        "truth.n_vehicles": len(config.vehicles),
    }
    for i, v in enumerate(config.vehicles):
        p = f"truth.vehicles[{i}]."
        truth[p + "name"] = v.name
        truth[p + "model"] = v.preset
        truth[p + "direction"] = int(v.motion.direction)
        truth[p + "speed"] = float(v.motion.speeds[0])
        truth[p + "gross_weight"] = float(v.model.gross_weight)
        truth[p + "static_axle_loads"] = [float(x) for x in v.model.static_wheel_loads]
        truth[p + "axle_spacing"] = [float(x) for x in v.model.axle_spacing]
        truth[p + "arrival_time"] = _arrival(v, beam.length)
    return truth


def liftoff_truth(batches: list[StepBatch], ids: list[int], t_end: float) -> dict[str, Any]:
    """Wheel lift-off of each vehicle up to ``t_end`` [s] (:mod:`vbi_ros.core.liftoff`), as
    ``truth.`` columns: per wheel (front first) the first time [s] (NaN: never) and the total
    duration [s] in which the contact force was negative or the wheel airborne."""
    t = np.concatenate([b.t for b in batches])
    keep = t <= t_end + END_SLACK
    out: dict[str, Any] = {}
    for i, vid in enumerate(ids):
        parts = [b.vehicles[vid] for b in batches]
        force = np.concatenate([p.contact_force for p in parts])[keep]
        air = [p.wheel_airborne for p in parts if p.wheel_airborne is not None]
        flags: NDArray[np.bool_] | None = np.concatenate(air)[keep] if len(air) == len(parts) else None
        rep = detect_liftoff(t[keep], force, flags)
        p = f"truth.vehicles[{i}]."
        out[p + "liftoff_first_time_s"] = [float("nan") if w.first_time is None else w.first_time
                                           for w in rep.wheels]
        out[p + "liftoff_duration_s"] = [w.total_duration for w in rep.wheels]
    return out


__all__ = ["ground_truth", "liftoff_truth"]
