"""Which scene marker arrays a live stream publishes: at a sim rate, thinned in wall time (no ROS).

The Foxglove ``MarkerArray`` of the scene (deflected beam, wheels) is visualisation: it is made
at ``ground_truth.markers.rate`` Hz of sim time (:class:`MarkerSchedule`, from the bridge shape
samples), and a stream running faster than real time publishes at most ``max_wall_rate`` of them
per wall second (:class:`WallRateLimit`; 0 = all). Times in s (sim or wall, as named).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

TOLERANCE_S = 1e-9
"""Sim-time slack of the schedule (sample times are float sums of the step)."""


@dataclass
class MarkerSchedule:
    """Shape samples that get a marker array: the first, then none sooner than 1/``rate_hz``
    of sim time after the previous one."""

    rate_hz: float
    next_t: float = 0.0  #: sim time of the next marker array [s]

    def due(self, t: float) -> bool:
        """Whether the shape sample at sim time ``t`` gets one (then the next is 1/rate later)."""
        if t < self.next_t - TOLERANCE_S:
            return False
        self.next_t = t + 1.0 / self.rate_hz
        return True


def state_index(steps: NDArray[np.float64], t: float) -> int:
    """Index of the engine step (of the sorted step times ``steps`` [s]) whose state a marker at
    sim time ``t`` shows: the first at or after ``t``, within the batch."""
    return int(np.clip(np.searchsorted(steps, t - TOLERANCE_S), 0, steps.size - 1))


@dataclass
class WallRateLimit:
    """At most ``max_rate`` releases per wall second (0: no limit)."""

    max_rate: float
    next_wall: float = 0.0  #: wall time from which the next one may go [s]

    def skip(self, now: float) -> bool:
        """Whether a release at wall time ``now`` is skipped (thinned)."""
        if self.max_rate <= 0:
            return False
        if now < self.next_wall:
            return True
        self.next_wall = now + 1.0 / self.max_rate
        return False
