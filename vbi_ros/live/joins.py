"""How long a joining vehicle's first samples wait for its subscribers (no ROS).

A vehicle that joins a running stream is held until the waited-for nodes that follow vehicles
subscribe to its topics (:meth:`vbi_ros.live.gate.StartGate.join_blockers`), but never more
than :data:`JOIN_WAIT_S` of wall time from the first time its release step was tried: then it
joins anyway and is counted *late* (each time its step is tried again past the limit, as the
node has always counted). Wall times in s of monotonic time.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import Enum

JOIN_WAIT_S = 5.0
"""Wall seconds a joining vehicle waits for the waited-for nodes to subscribe to its topics."""


class JoinVerdict(Enum):
    """Whether a joining vehicle's first samples may go out."""

    READY = "ready"  #: every follower has subscribed
    WAIT = "wait"  #: hold its release step
    LATE = "late"  #: the wait is over: it joins without them


@dataclass
class JoinWaits:
    """The joins being waited for, and how many went out late."""

    limit_s: float = JOIN_WAIT_S
    since: dict[str, float] = field(default_factory=dict)  #: vehicle -> first try [s]
    late: int = 0

    def tried(self, name: str, now: float) -> float:
        """Its release step is tried at ``now``; when it was first tried."""
        return self.since.setdefault(name, now)

    def verdict(self, name: str, blockers: Sequence[str], now: float) -> JoinVerdict:
        """The verdict on a tried join (:meth:`tried` first) with these ``blockers``."""
        if not blockers:
            return JoinVerdict.READY
        if now - self.since.get(name, now) >= self.limit_s:
            self.late += 1
            return JoinVerdict.LATE
        return JoinVerdict.WAIT

    def joined(self, name: str) -> None:
        """Its first samples went out."""
        self.since.pop(name, None)

    def late_text(self, name: str, blockers: Sequence[str]) -> str:
        """The warning of a late join."""
        return f"vehicle {name} joins after waiting {self.limit_s:g} s: {blockers[0]}"
