"""Damage that starts on a date and grows in campaign time.

A :class:`DamageGrowth` is a stiffness loss of the scenario's damage mechanism
(:mod:`vbi_ros.scenario.damage`: ``stiffness_loss`` over a zone [x − length/2, x + length/2]
[m], or ``global_stiffness_loss``) whose fraction follows a growth law in campaign time
t [days since the campaign's start], with onset t₀ = ``onset_day`` and final fraction D:

* ``step``:        d(t) = D for t ≥ t₀;
* ``linear``:      d(t) = D·min((t − t₀)/``growth_days``, 1);
* ``exponential``: d(t) = D·(1 − exp(−(t − t₀)/``growth_days``)) (``growth_days`` the time
  constant);

and d(t) = 0 before the onset. The EI of the elements of the zone is multiplied by 1 − d(t)
(several entries multiply). The level at each segment's mid-time is the segment's ground truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from vbi_ros.scenario.damage import GlobalStiffnessLoss, StiffnessLoss, element_factors

FloatArray = NDArray[np.float64]


class GrowthLaw(str, Enum):
    STEP = "step"
    LINEAR = "linear"
    EXPONENTIAL = "exponential"


@dataclass(frozen=True)
class DamageGrowth:
    """One damage entry (module docstring). ``x``/``length`` None: global stiffness loss."""

    fraction: float
    onset_day: float
    law: GrowthLaw = GrowthLaw.STEP
    growth_days: float = 0.0
    x: float | None = None
    length: float = 0.0

    def level(self, day: float) -> float:
        """d(t) at ``day`` [days since the start]."""
        if day < self.onset_day:
            return 0.0
        age = day - self.onset_day
        if self.law is GrowthLaw.STEP or self.growth_days <= 0:
            return self.fraction
        if self.law is GrowthLaw.LINEAR:
            return self.fraction * min(age / self.growth_days, 1.0)
        return self.fraction * (1.0 - math.exp(-age / self.growth_days))

    def element_factors(self, day: float, node_x: FloatArray) -> FloatArray:
        """Per-element EI factor at ``day`` on the mesh ``node_x``."""
        d = self.level(day)
        if d == 0.0:
            return np.ones(node_x.size - 1)
        entry = (GlobalStiffnessLoss(type="global_stiffness_loss", fraction=d) if self.x is None
                 else StiffnessLoss(type="stiffness_loss", x=self.x, length=self.length, fraction=d))
        return element_factors([entry], node_x)[0]


def damage_factors(entries: tuple[DamageGrowth, ...], day: float, node_x: FloatArray) -> FloatArray:
    """Product of the EI factors of every entry at ``day``."""
    f = np.ones(node_x.size - 1)
    for e in entries:
        f = f * e.element_factors(day, node_x)
    return f
