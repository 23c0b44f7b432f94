"""How fast a live stream releases its steps, and the wall time it was held back (no ROS).

:class:`RtfPacer`: at a real-time factor ``rtf`` > 0, release step k is due at wall time
``wall0 + (k - step0)·step/rtf``, counted from an *origin* (``wall0``, ``step0``) that restarts
whenever the factor changes or the stream was held back, so a stall is not caught up with a
burst. :class:`StallClock`: the wall time release steps waited for subscribers, for
acknowledgements or for a joining vehicle's subscribers, and how often each held a step (a step
held for several reasons in turn counts once, for the first).

Units: wall times in s of monotonic time, steps as release-step numbers, ``step_ns`` in ns of
sim time.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum


class Hold(Enum):
    """Why a release step waits."""

    JOIN = "join"  #: a joining vehicle's subscribers
    ACKS = "acks"  #: DDS acknowledgements (a writer's history would overflow)
    SUBSCRIBERS = "subscribers"  #: a probed subscriber's window is full


@dataclass
class RtfPacer:
    """Wall times at which release steps are due at a real-time factor (module docstring)."""

    step_ns: int
    wall0: float = 0.0
    step0: int = 0

    def restart(self, now: float, step: int) -> None:
        """Count from ``step`` released at wall time ``now``."""
        self.wall0, self.step0 = now, step

    def due(self, step: int, rtf: float) -> float:
        """Wall time at which ``step`` may go out (``rtf`` > 0)."""
        return self.wall0 + (step - self.step0) * self.step_ns * 1e-9 / rtf


@dataclass
class StallClock:
    """Wall time release steps were held back, and how often by each reason."""

    stalled_s: float = 0.0  #: finished holds [s]
    held_since: float | None = None  #: start of the current hold
    holds: dict[Hold, int] = field(default_factory=lambda: dict.fromkeys(Hold, 0))

    def hold(self, why: Hold, now: float) -> None:
        """The step waits at wall time ``now``; the first wait of a hold counts it."""
        if self.held_since is None:
            self.held_since = now
            self.holds[why] += 1

    def resume(self, now: float) -> bool:
        """The step goes out at ``now``; True if it had been held (pacing restarts then)."""
        if self.held_since is None:
            return False
        self.stalled_s += now - self.held_since
        self.held_since = None
        return True

    def stalled(self, now: float) -> float:
        """Wall time held so far [s], the current hold included."""
        return self.stalled_s + (now - self.held_since if self.held_since is not None else 0.0)
