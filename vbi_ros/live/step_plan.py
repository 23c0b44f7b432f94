"""What one release step of a live stream publishes (no ROS).

Besides messages, the :class:`~vbi_ros.live.release.ReleaseQueue` of a live stream holds
*markers* without a topic: :class:`Join` (a vehicle's first samples follow: its join gate
applies) and :class:`Leave` (its last samples went before: its publishers can retire). A
lift-off event travels as :class:`Tallied`: its message and what it adds to the counts in
``/diagnostics`` once it is published.

:class:`StepPlanner` peeks at a step once — its messages in release order, their count per
topic with the step's ``/clock`` tick, and the vehicles joining in it — however often a held
step is retried (the plan of a whole step is kept; a part within limits is cut anew each time,
as the limits change); the plan is dropped when the step goes out.

A step may go out in parts. A shared vehicle topic carries every vehicle's samples in each step
(two Imu messages per vehicle), more than a plain keep-last subscriber may have unread; given
``limits`` (messages per topic a part may carry), :meth:`StepPlanner.plan` hands out the longest
prefix of what is left of the step within them, in release order, and the step's ``/clock``
with its first part.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Generic, NamedTuple, TypeVar

from vbi_ros.live.release import Outgoing, ReleaseQueue

P = TypeVar("P")


@dataclass(frozen=True)
class Join:
    """Queue marker: a vehicle's first samples follow (its join gate applies)."""

    name: str


@dataclass(frozen=True)
class Leave:
    """Queue marker: a vehicle's last samples went before (its publishers can retire)."""

    name: str


@dataclass(frozen=True)
class Tallied(Generic[P]):
    """A lift-off event's message and what it adds to the counts in ``/diagnostics``."""

    message: P
    lifts: int  #: a wheel lifted
    vehicles: int  #: ... and it is the vehicle's first lift while in the event


class StepPlan(NamedTuple):
    """One release step, or the part of it that goes out next: its queued items in release
    order, the messages per topic (``/clock`` included, one, in the first part) and the
    vehicles whose first samples are in it."""

    step: int
    items: list[Outgoing[Any]]
    counts: dict[str, int]
    joins: list[str]
    first: bool = True  #: the step's ``/clock`` goes out with these items
    last: bool = True   #: nothing of the step is left after these items


def part_length(items: Sequence[Outgoing[Any]], limits: Mapping[str, int], start: int = 0) -> int:
    """How many of ``items[start:]`` (from the first) go out together with at most
    ``limits[topic]`` messages of each limited topic (unlimited topics and markers do not
    count)."""
    used: dict[str, int] = {}
    for i in range(start, len(items)):
        topic = items[i].topic
        cap = limits.get(topic)
        if cap is not None:
            n = used.get(topic, 0) + 1
            if n > cap:
                return i - start
            used[topic] = n
    return len(items) - start


class StepPlanner:
    """Plans release steps, once each, and the parts they go out in (see the module docstring)."""

    def __init__(self, clock_topic: str) -> None:
        self.clock_topic = clock_topic
        self._step: int | None = None
        self._items: list[Outgoing[Any]] = []
        self._done = 0  # items of the step already out
        self._whole: StepPlan | None = None  # the plan of what is left, without limits

    def plan(self, queue: ReleaseQueue[Any], step: int, limits: Mapping[str, int] | None = None) -> StepPlan:
        """The plan of ``step`` (queued in full: the engine has filled it), or with ``limits``
        of its next part: the longest prefix of what is left within them (empty when the first
        item left is over a limit of 0)."""
        if self._step != step:
            self._step, self._items, self._done, self._whole = step, queue.peek(step), 0, None
        if not limits:
            if self._whole is None:
                self._whole = self._part(len(self._items) - self._done)
            return self._whole
        return self._part(part_length(self._items, limits, self._done))

    def _part(self, n: int) -> StepPlan:
        start = self._done
        items = self._items[start:start + n]
        counts: dict[str, int] = {}
        joins = []
        for item in items:
            if isinstance(item.payload, Join):
                joins.append(item.payload.name)
            elif item.topic:
                counts[item.topic] = counts.get(item.topic, 0) + 1
        if start == 0:
            counts[self.clock_topic] = 1
        assert self._step is not None
        return StepPlan(self._step, items, counts, joins, start == 0, start + n == len(self._items))

    def released(self, plan: StepPlan | None = None) -> None:
        """The planned step (or ``plan``, a part of it) went out."""
        if plan is None or plan.last:
            self._step, self._items, self._done, self._whole = None, [], 0, None
        else:
            self._done += len(plan.items)
            self._whole = None
