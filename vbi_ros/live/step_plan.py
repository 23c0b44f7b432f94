"""What one release step of a live stream publishes (no ROS).

Besides messages, the :class:`~vbi_ros.live.release.ReleaseQueue` of a live stream holds
*markers* without a topic: :class:`Join` (a vehicle's first samples follow: its join gate
applies) and :class:`Leave` (its last samples went before: its publishers can retire). A
lift-off event travels as :class:`Tallied`: its message and what it adds to the counts in
``/diagnostics`` once it is published.

:class:`StepPlanner` plans a step once — its messages in release order, their count per topic
with the step's ``/clock`` tick, and the vehicles joining in it — however often a held step is
retried; the plan is dropped when the step goes out.
"""

from __future__ import annotations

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
    """One release step: its queued items in release order, the messages per topic
    (``/clock`` included: one) and the vehicles whose first samples are in it."""

    step: int
    items: list[Outgoing[Any]]
    counts: dict[str, int]
    joins: list[str]


class StepPlanner:
    """Plans release steps, once each (see the module docstring)."""

    def __init__(self, clock_topic: str) -> None:
        self.clock_topic = clock_topic
        self._plan: StepPlan | None = None

    def plan(self, queue: ReleaseQueue[Any], step: int) -> StepPlan:
        """The plan of ``step`` (queued in full: the engine has filled it)."""
        if self._plan is None or self._plan.step != step:
            items = queue.peek(step)
            counts: dict[str, int] = {}
            joins = []
            for item in items:
                if isinstance(item.payload, Join):
                    joins.append(item.payload.name)
                elif item.topic:
                    counts[item.topic] = counts.get(item.topic, 0) + 1
            counts[self.clock_topic] = 1
            self._plan = StepPlan(step, items, counts, joins)
        return self._plan

    def released(self) -> None:
        """The planned step went out."""
        self._plan = None
