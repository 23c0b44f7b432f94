"""Wheel lift-off of a live stream as events (no ROS): when a wheel lifts, when it lands, and
each vehicle's whole record when it leaves or the run ends.

:class:`VehicleLiftoff` feeds one vehicle's contact forces (and, with ``solver.contact:
unilateral``, the solver's airborne flags) batch by batch to a
:class:`~vbi_ros.core.liftoff.LiftoffTracker` and turns what is new in its report into
:class:`LiftoffEvent` s, so the intervals are those :func:`~vbi_ros.core.liftoff.detect_liftoff`
finds on the whole history (the offline result's ``liftoff()``), whatever the batching:

* ``lift``: the first lifted sample of an interval (``t`` = its start) [s of sim time];
* ``land``: the first sample back in contact (``t`` = the interval's end, with its ``start``,
  ``duration`` and ``min_force`` [N], 0 when the wheel was only airborne);
* ``summary``: the vehicle's :class:`~vbi_ros.core.liftoff.LiftoffReport` (per wheel first
  time, total duration, intervals; an interval still lifted at the end of the run is open and
  ends at the last sample), at its last sample (``left``: true) or at the end of the run.

Wheels are numbered from 1 (front) in the events, as in ``contact_force_1..N``.
:class:`LiftoffLog` gathers the summaries into the one-line account a run logs at its end;
:class:`LiftoffTally` keeps the counts a live run reports in ``/diagnostics``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from vbi_ros.core.liftoff import LiftoffReport, LiftoffTracker, format_liftoff

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


class LiftoffKind(str, Enum):
    LIFT = "lift"
    LAND = "land"
    SUMMARY = "summary"


@dataclass(frozen=True)
class LiftoffEvent:
    """One lift-off event of vehicle ``vehicle`` at sim time ``t`` [s] (see the module docstring)."""

    kind: LiftoffKind
    vehicle: str
    vehicle_id: int
    t: float
    wheel: int = 0  #: 1-based; 0 for a summary
    start: float | None = None  #: land: start of the interval [s]
    min_force: float | None = None  #: land: most tensile force [N] (0 if only airborne)
    report: LiftoffReport | None = None  #: summary
    left: bool = False  #: summary: the vehicle left (else the run ended with it in the event)

    @property
    def duration(self) -> float | None:
        """land: ``t − start`` [s]."""
        return None if self.start is None else self.t - self.start

    def as_dict(self) -> dict[str, object]:
        out: dict[str, object] = {"event": self.kind.value, "vehicle": self.vehicle, "vehicle_id": self.vehicle_id,
                                  "t": self.t}
        if self.kind is LiftoffKind.SUMMARY:
            assert self.report is not None
            out.update(self.report.as_dict())
            out["left"] = self.left
        else:
            out["wheel"] = self.wheel
        if self.kind is LiftoffKind.LAND:
            out.update(start=self.start, duration=self.duration, min_force=self.min_force)
        return out

    def to_json(self) -> str:
        return json.dumps(self.as_dict(), sort_keys=True)


class VehicleLiftoff:
    """Lift-off events of one vehicle from its samples, in time order (module docstring)."""

    def __init__(self, name: str, vehicle_id: int, n_wheels: int) -> None:
        self.name = name
        self.vehicle_id = int(vehicle_id)
        self.tracker = LiftoffTracker(n_wheels)
        self._lifts = [0] * int(n_wheels)  # intervals per wheel whose start was reported
        self._lands = [0] * int(n_wheels)  # ... whose end was reported
        self._open = False  # an interval is still lifted
        self.summarised = False

    def update(self, t: FloatArray, force: FloatArray, airborne: BoolArray | None = None) -> list[LiftoffEvent]:
        """Feed samples at times ``t`` (n,) [s]: forces (n, n_wheels) [N, positive pressing],
        airborne flags or ``None``; the events they complete, in time order."""
        self.tracker.update(t, force, airborne)
        f = np.asarray(force)
        if not self._open and not (f.size and (f < 0.0).any()) and not (airborne is not None and np.any(airborne)):
            return []
        report = self.tracker.report()
        events = []
        self._open = False
        for w, wheel in enumerate(report.wheels):
            for iv in wheel.intervals[self._lifts[w]:]:
                events.append(LiftoffEvent(LiftoffKind.LIFT, self.name, self.vehicle_id, iv.start, w + 1))
            self._lifts[w] = len(wheel.intervals)
            for iv in wheel.intervals[self._lands[w]:]:
                if iv.open:
                    self._open = True
                    break
                events.append(LiftoffEvent(LiftoffKind.LAND, self.name, self.vehicle_id, iv.end, w + 1,
                                           start=iv.start, min_force=iv.min_force))
                self._lands[w] += 1
        events.sort(key=lambda e: (e.t, e.wheel, e.kind is LiftoffKind.LAND))
        return events

    def summary(self, t: float, left: bool) -> LiftoffEvent:
        """The vehicle's report so far as a summary at ``t`` [s]."""
        self.summarised = True
        return LiftoffEvent(LiftoffKind.SUMMARY, self.name, self.vehicle_id, float(t),
                            report=self.tracker.report(), left=left)


class LiftoffLog:
    """The summaries of a run, for the line it logs at the end (like ``vbi-ros simulate``)."""

    def __init__(self, max_vehicles: int = 10) -> None:
        self.max_vehicles = int(max_vehicles)
        self.vehicles = 0
        self.lifted: list[tuple[str, LiftoffReport]] = []  #: the first ``max_vehicles`` that lifted
        self.vehicles_lifted = 0
        self.intervals = 0
        self.wheels = 0
        self.first: tuple[float, str, int] | None = None  #: (t [s], vehicle, 1-based wheel)

    def add(self, summary: LiftoffEvent) -> None:
        report = summary.report
        if report is None:
            return
        self.vehicles += 1
        if not report.lifted:
            return
        self.vehicles_lifted += 1
        if len(self.lifted) < self.max_vehicles:
            self.lifted.append((summary.vehicle, report))
        for w in report.wheels:
            if w.first_time is None:
                continue
            self.wheels += 1
            self.intervals += len(w.intervals)
            if self.first is None or w.first_time < self.first[0]:
                self.first = (w.first_time, summary.vehicle, w.wheel + 1)

    def lines(self) -> list[str]:
        """One summary line, then the lift-off lines of the first ``max_vehicles`` that lifted."""
        if self.first is None:
            return [f"lift-off: none (every contact force >= 0 throughout, {self.vehicles} vehicle(s))"]
        t, name, wheel = self.first
        head = (f"lift-off: {self.intervals} interval(s) on {self.wheels} wheel(s) of {self.vehicles_lifted} "
                f"of {self.vehicles} vehicle(s); first {name} wheel {wheel} at t {t:.3f} s")
        more = self.vehicles_lifted - len(self.lifted)
        details = [line.strip() for name, rep in self.lifted for line in format_liftoff(name, rep)]
        return [head, *details, *([f"(+{more} more vehicle(s) with lift-off)"] if more > 0 else [])]


class LiftoffTally:
    """The lift-off counts of ``/diagnostics``: wheel lifts, and vehicles that lifted a wheel,
    counted when their events are published. :meth:`queued` says what an event will add: a
    lift adds one, and one vehicle if it is that vehicle's first lift since it joined (its
    summary, when it leaves, closes its account)."""

    def __init__(self) -> None:
        self.lifts = 0  #: published lift events
        self.vehicles = 0  #: published first lifts of a vehicle
        self._lifted: set[str] = set()  # vehicles in the event with a lift queued

    def queued(self, event: LiftoffEvent) -> tuple[int, int]:
        """(lifts, vehicles) that ``event`` adds once published."""
        if event.kind is LiftoffKind.LIFT:
            if event.vehicle in self._lifted:
                return 1, 0
            self._lifted.add(event.vehicle)
            return 1, 1
        if event.kind is LiftoffKind.SUMMARY:
            self._lifted.discard(event.vehicle)
        return 0, 0

    def published(self, lifts: int, vehicles: int) -> None:
        """An event that adds ``lifts`` and ``vehicles`` (from :meth:`queued`) went out."""
        self.lifts += lifts
        self.vehicles += vehicles


__all__ = ["LiftoffEvent", "LiftoffKind", "LiftoffLog", "LiftoffTally", "VehicleLiftoff"]
