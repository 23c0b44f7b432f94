"""Damage that starts on a date and grows in campaign time.

A :class:`DamageGrowth` is one damage mechanism whose level follows a growth law in campaign
time t [days since the campaign's start], with onset t₀ = ``onset_day`` and final level D
(``fraction``):

* ``step``:        d(t) = D for t ≥ t₀;
* ``linear``:      d(t) = D·min((t − t₀)/``growth_days``, 1);
* ``exponential``: d(t) = D·(1 − exp(−(t − t₀)/``growth_days``)) (``growth_days`` the time
  constant);

and d(t) = 0 before the onset. The level at each segment's mid-time is the segment's ground
truth. What the level d means depends on the kind:

* ``stiffness_loss`` (the scenario's mechanism, :mod:`vbi_ros.scenario.damage`): EI × (1 − d)
  for the elements whose midpoint lies in [x − length/2, x + length/2] [m]; with ``x`` None a
  ``global_stiffness_loss`` (every element).
* ``support_degradation``: from the onset the support at ``x`` is an elastic vertical spring of
  stiffness k(t) = k₀·(1 − d(t)) [N/m] (its rotational stiffness unchanged), k₀ = ``stiffness``
  or, if that is None, the scenario support's own finite vertical stiffness. Before the onset
  the support is the scenario's (a rigid pin stays rigid): choose k₀ well above the bridge's
  stiffness at the support (at the end support of the Z24-like bridge k₀ = 1e10 N/m moves f1
  by 0.04 %, f3 by 0.4 %) so that the onset itself is a small step.
* ``crack``: an open crack of depth ratio a/h = d at ``x`` in a section of depth h = ``depth``
  [m], modelled as the local loss of flexural rigidity of M.K. Christides and A.D.S. Barr
  ("One-dimensional theory of cracked Bernoulli-Euler beams", Int. J. Mech. Sci. 26 (1984)
  639–648) in the simplified linear form of J.K. Sinha, M.I. Friswell and S. Edwards,
  "Simplified models for the location of cracks in beam structures using measured vibration
  data", J. Sound Vib. 251 (2002) 13–38: EI falls linearly from EI₀ at |ξ − x| = l_c to
  EI_c = EI₀·(1 − a/h)³ at the crack (I of the remaining ligament of a rectangular section),
  l_c = 1.5·h on each side:
  EI(ξ)/EI₀ = 1 − (1 − (1 − a/h)³)·max(0, 1 − |ξ − x|/l_c). The FE elements have a constant
  EI each: the harmonic mean of the profile over the element, its flexibility-equivalent EI
  (exact for a constant moment over the element: the rotation ∫M/EI dξ). It converges much
  faster than the arithmetic mean, which overstates the stiffness: with 1 m elements and
  h = 1.6 m, a/h = 0.5 on the Z24-like bridge, the f1 shift is −10.83 % against −10.87 % on
  a mesh 8× finer (harmonic means on both; the arithmetic mean on 1 m elements: −9.95 %).
  The part of the zone off the beam is dropped.

The EI factors of several entries multiply; of two active support entries at the same
support, the later one in the list sets its spring.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vbi_ros.core.beam import Support
from vbi_ros.errors import ScenarioError, field_error
from vbi_ros.scenario.damage import GlobalStiffnessLoss, StiffnessLoss, element_factors

FloatArray = NDArray[np.float64]

CRACK_ZONE_PER_DEPTH = 1.5
"""l_c / h: half-length of the crack's reduced-EI zone per section depth (Sinha et al. 2002)."""


class GrowthLaw(str, Enum):
    STEP = "step"
    LINEAR = "linear"
    EXPONENTIAL = "exponential"


class DamageKind(str, Enum):
    STIFFNESS_LOSS = "stiffness_loss"   # x None: global stiffness loss
    SUPPORT_DEGRADATION = "support_degradation"
    CRACK = "crack"


@dataclass(frozen=True)
class DamageGrowth:
    """One damage entry (module docstring). Stiffness loss with ``x``/``length`` None: global
    stiffness loss. ``depth`` [m]: the crack's section depth h; ``stiffness`` [N/m]: the support
    spring k₀ at the onset (None: the scenario support's own)."""

    fraction: float
    onset_day: float
    law: GrowthLaw = GrowthLaw.STEP
    growth_days: float = 0.0
    x: float | None = None
    length: float = 0.0
    kind: DamageKind = DamageKind.STIFFNESS_LOSS
    depth: float = 0.0
    stiffness: float | None = None

    @property
    def type_name(self) -> str:
        """The campaign file's ``type`` of the entry."""
        if self.kind is DamageKind.STIFFNESS_LOSS and self.x is None:
            return "global_stiffness_loss"
        return self.kind.value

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
        """Per-element EI factor at ``day`` on the mesh ``node_x`` (ones for a support)."""
        d = self.level(day)
        if d == 0.0 or self.kind is DamageKind.SUPPORT_DEGRADATION:
            return np.ones(node_x.size - 1)
        if self.kind is DamageKind.CRACK:
            assert self.x is not None
            return crack_ei_factors(node_x, self.x, self.depth, d)
        entry = (GlobalStiffnessLoss(type="global_stiffness_loss", fraction=d) if self.x is None
                 else StiffnessLoss(type="stiffness_loss", x=self.x, length=self.length, fraction=d))
        return element_factors([entry], node_x)[0]

    def state(self, day: float) -> dict[str, Any]:
        """The entry's ground truth at ``day``: type, level and what the level means."""
        d = self.level(day)
        out: dict[str, Any] = {"type": self.type_name, "level": d, "active": day >= self.onset_day}
        if self.kind is DamageKind.CRACK:
            assert self.x is not None
            lc = CRACK_ZONE_PER_DEPTH * self.depth
            out.update({"x": self.x, "depth": self.depth, "crack_depth_ratio": d,
                        "ei_factor_at_crack": (1.0 - d) ** 3, "zone": [self.x - lc, self.x + lc]})
        elif self.kind is DamageKind.SUPPORT_DEGRADATION:
            out.update({"x": self.x, "stiffness_at_onset": self.stiffness})
        elif self.x is not None:
            out.update({"x": self.x, "length": self.length, "ei_factor": 1.0 - d})
        else:
            out["ei_factor"] = 1.0 - d
        return out


def _log_mean(a: float, b: float) -> float:
    """(b − a)/ln(b/a), a if a = b (a, b > 0)."""
    return a if abs(b - a) <= 1e-12 * a else (b - a) / math.log(b / a)


def crack_ei_factors(node_x: FloatArray, x: float, depth: float, depth_ratio: float) -> FloatArray:
    """Per-element EI/EI₀ of a crack of depth ratio a/h = ``depth_ratio`` at ``x`` [m] in a
    section of depth ``depth`` [m] (module docstring): each element's flexibility-equivalent
    value, the harmonic mean of the linear profile p(ξ) over it, L_e / ∫ dξ/p(ξ), integrated
    exactly piece by piece (∫ dξ/p = Δξ / logmean(p_a, p_b) on a linear piece)."""
    lc = CRACK_ZONE_PER_DEPTH * depth
    drop = 1.0 - (1.0 - depth_ratio) ** 3
    breaks = np.array([x - lc, x, x + lc])

    def profile(xi: float) -> float:
        return 1.0 - drop * max(0.0, 1.0 - abs(xi - x) / lc)

    out = np.ones(node_x.size - 1)
    for e in np.flatnonzero((node_x[1:] > x - lc) & (node_x[:-1] < x + lc)):
        lo, hi = float(node_x[e]), float(node_x[e + 1])
        pts = [lo, *(float(b) for b in breaks if lo < b < hi), hi]
        compliance = sum((b - a) / _log_mean(profile(a), profile(b)) for a, b in zip(pts[:-1], pts[1:]))
        out[e] = (hi - lo) / compliance
    return out


def damage_factors(entries: tuple[DamageGrowth, ...], day: float, node_x: FloatArray) -> FloatArray:
    """Product of the EI factors of every entry at ``day``."""
    f = np.ones(node_x.size - 1)
    for e in entries:
        f = f * e.element_factors(day, node_x)
    return f


def support_index(supports: tuple[Support, ...], x: float, length: float) -> int | None:
    """Index of the support at ``x`` [m] (within 1e-6 of the span), None if there is none."""
    for j, s in enumerate(supports):
        if abs(s.x - x) <= 1e-6 * length:
            return j
    return None


def damaged_supports(entries: tuple[DamageGrowth, ...], day: float, supports: tuple[Support, ...],
                     length: float) -> tuple[Support, ...]:
    """The supports at ``day``: each active ``support_degradation`` entry makes its support a
    vertical spring k₀·(1 − d(t)) (module docstring); :class:`ScenarioError` naming the field
    when the entry's ``x`` is no support or a rigid support has no ``stiffness``."""
    out = list(supports)
    for i, e in enumerate(entries):
        if e.kind is not DamageKind.SUPPORT_DEGRADATION:
            continue
        assert e.x is not None
        j = support_index(supports, e.x, length)
        if j is None:
            raise field_error(ScenarioError, f"damage[{i}].x", e.x,
                              f"no support of the bridge there (supports at x = {[s.x for s in supports]} m)")
        own = supports[j].vertical_stiffness
        k0 = e.stiffness if e.stiffness is not None else own
        if not (0 < k0 < math.inf):
            raise field_error(ScenarioError, f"damage[{i}].stiffness", e.stiffness,
                              f"the support at x = {e.x:g} m is {'rigid' if own == math.inf else 'free'}: give "
                              "the vertical spring stiffness it becomes at the onset (N/m, > 0)")
        if day < e.onset_day:
            continue
        out[j] = Support(out[j].x, k0 * (1.0 - e.level(day)), out[j].rotational_stiffness)
    return tuple(out)
