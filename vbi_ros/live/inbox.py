"""Injections waiting to be parsed, and the admission rules of a running stream (no ROS).

Injections arrive faster than they may be parsed (about 1 ms each): :class:`Inbox` holds at most
:data:`INBOX_MAX` of them (more are dropped and counted) and hands out at most
:data:`INJECTIONS_PER_TICK` at a time, so a flood cannot stall the stream. An injection is then
refused when :func:`admission_refusal` or :func:`run_refusal` says why (after
:func:`~vbi_ros.live.injection.parse_injection`); every refusal is one line for the log.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

INBOX_MAX = 10_000
"""Injections that may wait to be parsed; more are dropped and counted."""
INJECTIONS_PER_TICK = 20
"""Injections parsed per tick (about 1 ms each), so a flood cannot stall the stream."""


@dataclass
class Inbox:
    """Raw injections in arrival order (see the module docstring)."""

    max_waiting: int = INBOX_MAX
    per_take: int = INJECTIONS_PER_TICK
    dropped: int = 0  #: injections refused because the inbox was full
    _waiting: deque[str] = field(default_factory=deque)

    def put(self, raw: str) -> str | None:
        """Keep an arrived injection; why it was dropped instead (None: kept)."""
        if len(self._waiting) >= self.max_waiting:
            self.dropped += 1
            return f"{self.max_waiting} injections are already waiting: this one is dropped"
        self._waiting.append(raw)
        return None

    def take(self) -> list[str]:
        """The oldest waiting injections, at most :attr:`per_take`, removed from the inbox."""
        return [self._waiting.popleft() for _ in range(min(self.per_take, len(self._waiting)))]

    def __len__(self) -> int:
        return len(self._waiting)


def admission_refusal(queued_or_running: int, max_vehicles: int) -> str | None:
    """Why a vehicle cannot be admitted with ``queued_or_running`` vehicles queued or in the
    event (None: it can)."""
    if queued_or_running >= max_vehicles:
        return (f"admission limit: {max_vehicles} vehicles are queued or on the way "
                "(parameter max_vehicles)")
    return None


def run_refusal(run: str, token: str) -> str | None:
    """Why an injection for run ``run`` ('' = any) is not for this run of ``token`` ('' = any)."""
    if token and run and run != token:
        return (f"injection: run = {run[:16]!r}: meant for another run "
                f"(this one is {token!r}); two runs share this ROS domain")
    return None
