"""What one sweep run produced and the JSON record that describes it.

:class:`RunData` is a run's output before serialisation (samples, ground truth, duration
[s]); :class:`RunOutcome` is what a worker sends back (the record and, on success, the run's
Parquet bytes). The record (:func:`run_record`, :func:`failed_record`) is stored in the run's
file and in ``runs.parquet``: format version, status, parameters, sensor seed, hashes of the
scenario and the output plan, ground truth, wall time [s] and sample counts.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any

from vbi_ros.sweep.plan import OutputPlan
from vbi_ros.sweep.resolve import ResolvedRun
from vbi_ros.sweep.samples import GroupSamples
from vbi_ros.sweep.spec import FORMAT_VERSION, Sweep


class RunStatus(str, Enum):
    """Whether a run produced its samples."""

    OK = "ok"
    FAILED = "failed"


@dataclass(frozen=True)
class RunOutcome:
    """What a worker sends back: the run's record and, when it succeeded, its Parquet bytes."""

    index: int
    status: RunStatus
    record: dict[str, Any]
    payload: bytes | None = None
    error: str | None = None


@dataclass(frozen=True)
class RunData:
    """Everything one run produced (before serialisation)."""

    run: ResolvedRun
    samples: tuple[GroupSamples, ...]
    truth: dict[str, Any]
    duration: float
    extra: dict[str, Any] = field(default_factory=dict)


def run_record(data: RunData, sweep: Sweep, plan: OutputPlan, wall: float,
               n_samples: int) -> dict[str, Any]:
    """The JSON record of a run (stored in its file and in ``runs.parquet``); ``wall`` [s]."""
    return {
        "format_version": FORMAT_VERSION,
        "run": data.run.index,
        "status": RunStatus.OK.value,
        "params": data.run.params,
        "sensor_seed": data.run.sensor_seed,
        "scenario_sha256": data.run.scenario_hash(),
        "outputs_sha256": plan.digest(),
        "truth": data.truth,
        "wall_time_s": wall,
        "n_samples": n_samples,
        "groups": {s.group.value: {"channels": list(s.channels), "n": int(s.t.size)}
                   for s in data.samples},
        "scenario": data.extra.get("scenario_json", ""),
    }


def failed_record(index: int, params: dict[str, Any], message: str, wall: float) -> dict[str, Any]:
    """The JSON record of a failed run: its parameters (empty when they cannot be resolved),
    the one-line error and the wall time [s] spent."""
    return {"format_version": FORMAT_VERSION, "run": index, "status": RunStatus.FAILED.value,
            "params": params, "truth": {}, "wall_time_s": wall,
            "n_samples": 0, "error": message}


__all__ = ["RunData", "RunOutcome", "RunStatus", "failed_record", "run_record"]
