"""The recorder's time-source state machine, without ROS: which clock dates a recorded message.

A bag's log times come either from ``/clock`` (sim time) or from the recorder's node clock
(system time). :class:`MessageDating` decides which, and dates each message:

* ``time_source: sim`` or ``system`` fixes the choice; ``auto`` takes sim time as soon as a
  ``/clock`` tick arrives, and system time when no ``/clock`` publisher has appeared within
  ``clock_wait_s`` of the start (a publisher that has not ticked yet keeps it waiting).
* Until the choice is made, messages wait in a bounded list (``max_pending``; beyond it they
  are counted in :attr:`MessageDating.pending_dropped`), then are dated by the chosen clock.
* On sim time, a message gets the sim time of the last tick *published* before it
  (:class:`~vbi_ros.bag.timesource.SimTimeline`, by source timestamps); while a later tick may
  still arrive it is held, and released when one does, or after ``settle_after_s`` of wall
  time (``/clock`` paused or stopped) with the last tick's time.
* A ``/clock`` that appears after recording started on system time in ``auto`` mode is
  reported, and system time is kept (one consistent timeline).

Every method takes ``now`` [s, monotonic] and returns the messages it has dated, as
``(topic id, log time [ns], bytes)``; decisions and warnings go to the callbacks. Nothing here
reads a clock, so the rules are tested in-process with a fake one.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from vbi_ros.bag.timesource import SimTimeline, TimeSource

Dated = tuple[int, int, bytes]
"""(topic id, log time [ns], serialised message)."""


@dataclass
class MessageDating:
    """See the module docstring. ``on_decide(mode, why)`` is called once, when the clock is
    chosen (also for a fixed ``time_source``, at construction); ``on_warn(text)`` for the
    late-``/clock`` note."""

    time_source: TimeSource
    clock_wait_s: float
    started: float  # monotonic s
    on_decide: Callable[[TimeSource, str], None]
    on_warn: Callable[[str], None]
    max_pending: int = 100_000
    timeline_ticks: int = 20_000
    settle_after_s: float = 0.25
    mode: TimeSource | None = None
    clock_ns: int = 0  # sim time of the last tick [ns]
    pending_dropped: int = 0
    _clock_seen: bool = False
    _timeline: SimTimeline = field(init=False)
    _pending: deque[tuple[int, int, int, bytes]] = field(default_factory=deque)  # tid, src, wall ns, data
    _awaiting: list[tuple[int, int, bytes, float]] = field(default_factory=list)  # tid, src, data, held since

    def __post_init__(self) -> None:
        self._timeline = SimTimeline(max_ticks=self.timeline_ticks)
        if self.time_source == TimeSource.SYSTEM:
            self.mode = TimeSource.SYSTEM
            self.on_decide(TimeSource.SYSTEM, "time_source parameter")

    @property
    def held(self) -> int:
        """Messages not yet dated (undecided clock, or waiting for a later tick)."""
        return len(self._pending) + len(self._awaiting)

    # -- inputs ---------------------------------------------------------------------------
    def ticks(self, ticks: Iterable[tuple[int, int]], now: float) -> list[Dated]:
        """``/clock`` ticks as (source timestamp [ns], 0 if unknown; sim time [ns]), taken at
        ``now`` (monotonic s)."""
        ticked = False
        for src, ns in ticks:
            if src > 0:
                if self._timeline.add_tick(src, ns):
                    self.clock_ns = ns
                    ticked = True
            else:  # no source timestamp: the last tick received tells the time
                self.clock_ns = ns
                ticked = True
        if not ticked:
            return []
        out = self._release()
        if not self._clock_seen:
            self._clock_seen = True
            if self.mode is None:
                out += self._decide(TimeSource.SIM, "/clock is published", now)
            elif self.mode == TimeSource.SYSTEM and self.time_source == TimeSource.AUTO:
                self.on_warn("/clock appeared after recording started on system time; "
                             "keeping system time for a consistent timeline")
        return out

    def messages(self, tid: int, items: Iterable[tuple[int, bytes]], wall_ns: int, now: float) -> list[Dated]:
        """Messages of topic ``tid`` as (source timestamp [ns], bytes), received at ``wall_ns``
        (system time) and ``now`` (monotonic s)."""
        mode = self.mode
        if mode is TimeSource.SYSTEM:
            return [(tid, wall_ns, data) for _src, data in items]
        out: list[Dated] = []
        for src, data in items:
            if mode is TimeSource.SIM:
                out += self._on_sim(tid, src, data, now)
            elif len(self._pending) < self.max_pending:
                self._pending.append((tid, src, wall_ns, data))
            else:
                self.pending_dropped += 1
        return out

    def check_wait(self, now: float, clock_publishers: bool) -> list[Dated]:
        """``auto``: system time once ``clock_wait_s`` have passed without a ``/clock``
        publisher (``clock_publishers``: whether another node publishes ``/clock``)."""
        if self.mode is None and self.time_source == TimeSource.AUTO:
            if now - self.started >= self.clock_wait_s and not clock_publishers:
                return self._decide(TimeSource.SYSTEM, f"no /clock publisher within {self.clock_wait_s:g} s", now)
        return []

    def settle(self, now: float) -> list[Dated]:
        """Release what has waited ``settle_after_s`` for a later tick (last tick's time)."""
        return self._release(force_before=now - self.settle_after_s)

    def finish(self, now: float) -> list[Dated]:
        """The recording stops: decide if undecided (system time) and date everything held."""
        out: list[Dated] = []
        if self.mode is None:
            why = ("stopped before any /clock message arrived" if self.time_source == TimeSource.SIM
                   else "stopped before /clock was seen")
            out += self._decide(TimeSource.SYSTEM, why, now)
        return out + self._release(force_before=float("inf"))

    # -- rules ----------------------------------------------------------------------------
    def _decide(self, mode: TimeSource, why: str, now: float) -> list[Dated]:
        if self.mode is not None:
            return []
        self.mode = mode
        self.on_decide(mode, why)
        out: list[Dated] = []
        while self._pending:
            tid, src, wall_ns, data = self._pending.popleft()
            if mode == TimeSource.SIM:
                out += self._on_sim(tid, src, data, now)
            else:
                out.append((tid, wall_ns, data))
        return out

    def _on_sim(self, tid: int, src: int, data: bytes, now: float) -> list[Dated]:
        stamp = self._timeline.resolve(src) if src > 0 else self._timeline.latest
        if stamp is None:
            self._awaiting.append((tid, src, data, now))
            return []
        return [(tid, stamp, data)]

    def _release(self, force_before: float | None = None) -> list[Dated]:
        if not self._awaiting:
            return []
        keep: list[tuple[int, int, bytes, float]] = []
        out: list[Dated] = []
        timeline = self._timeline
        for item in self._awaiting:
            tid, src, data, since = item
            stamp = timeline.resolve(src)
            if stamp is None and force_before is not None and since <= force_before:
                stamp = timeline.settle(src)
            if stamp is None:
                keep.append(item)
            else:
                out.append((tid, stamp, data))
        self._awaiting = keep
        return out
