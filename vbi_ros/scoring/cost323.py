"""COST 323 accuracy classes of a WIM system from a sample of relative errors [%].

**Classes and tolerances** (COST 323 European specification on WIM of road vehicles, 1999,
Table "Tolerances of the accuracy classes", as recalled — see docs/algorithms.md for the
source and its limits): for the classes A(5), B+(7), B(10), C(15), D+(20), D(25) the tolerance
δ [±%] of each criterion is

=================  ====  =====  ====  ====  =====  ====
criterion          A(5)  B+(7)  B(10) C(15) D+(20) D(25)
=================  ====  =====  ====  ====  =====  ====
gross weight          5      7    10    15     20    25
group of axles        7     10    13    18     23    28
single axle           8     11    15    20     25    30
axle of a group      10     14    20    25     30    35
=================  ====  =====  ====  ====  =====  ====

(speed and inter-axle distance, not COST 323 weight criteria, are scored the same way with
δ = 2/3/4/6/8/10 % for information). A criterion that reaches none is class ``E``.

**Acceptance test.** For a class of tolerance δ, the achieved π is the fraction of the n
errors with |e| ≤ δ. The class is accepted when π ≥ π0 with

    π0(n) = π∞ + u₁₋α·√(π∞·(1 − π∞)/n),     u₁₋α = Φ⁻¹(1 − α), 1 − α = 95 %,

i.e. when the sample shows at confidence 1 − α (one-sided, normal approximation of the
binomial) that the population fraction within ±δ exceeds π∞. π∞, the level required of the
population, depends on the test conditions (r1 full repeatability, r2 extended repeatability,
r3 limited reproducibility, R1 limited reproducibility, R2 full/extended reproducibility) and
the environmental repeatability (I, II, III): table :data:`PI_INFINITY`. **This is a
reconstruction**, not the specification's text: the specification's π0 table could not be
consulted when this was written; its structure (π0 from n, the conditions, the environment
and a 1 − α = 95 % confidence bound on a normal model) is kept, the values of π∞ are ours,
decreasing from r1-I to R2-III as the specification's do. π0 > 1 means the sample is too small
for any class under those conditions (``min_sample_size`` is reported): one crossing never
earns a class. The class reached is the tightest accepted one; a criterion without data is
``not assessed``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np
from scipy.special import ndtri

from vbi_ros.errors import ScenarioError, field_error


class Criterion(str, Enum):
    GROSS_WEIGHT = "gross_weight"
    GROUP_OF_AXLES = "group_of_axles"
    SINGLE_AXLE = "single_axle"
    AXLE_OF_GROUP = "axle_of_group"
    SPEED = "speed"
    AXLE_SPACING = "axle_spacing"


class TestConditions(str, Enum):
    """COST 323 test conditions."""

    __test__ = False  # not a pytest class

    R1_FULL_REPEATABILITY = "r1"  # one vehicle, one load, one speed, many passes
    R2_EXTENDED_REPEATABILITY = "r2"  # a few vehicles, a few speeds and loads
    R3_LIMITED_REPRODUCIBILITY = "r3"  # a small set of vehicles, various speeds and loads
    LIMITED_REPRODUCIBILITY = "R1"  # a sample of calibrated vehicles of the traffic
    FULL_REPRODUCIBILITY = "R2"  # a large sample of the traffic (the usual traffic test)


class Environment(str, Enum):
    """COST 323 environmental repeatability."""

    I = "I"  # noqa: E741 - the specification's name: environment repeatable (hours)
    II = "II"  # limited: days, a few conditions
    III = "III"  # extended: a whole year, all seasons


CLASSES: tuple[str, ...] = ("A(5)", "B+(7)", "B(10)", "C(15)", "D+(20)", "D(25)")
WORST = "E"
NOT_ASSESSED = "not assessed"
ALPHA = 0.05
"""1 − α = 95 %: the confidence of the acceptance test."""

TOLERANCES: Mapping[Criterion, tuple[float, ...]] = {
    Criterion.GROSS_WEIGHT: (5, 7, 10, 15, 20, 25),
    Criterion.GROUP_OF_AXLES: (7, 10, 13, 18, 23, 28),
    Criterion.SINGLE_AXLE: (8, 11, 15, 20, 25, 30),
    Criterion.AXLE_OF_GROUP: (10, 14, 20, 25, 30, 35),
    Criterion.SPEED: (2, 3, 4, 6, 8, 10),
    Criterion.AXLE_SPACING: (2, 3, 4, 6, 8, 10),
}
"""δ [±%] for the classes of :data:`CLASSES`, in order."""

PI_INFINITY: Mapping[TestConditions, Mapping[Environment, float]] = {
    TestConditions.R1_FULL_REPEATABILITY: {Environment.I: 0.975, Environment.II: 0.970, Environment.III: 0.965},
    TestConditions.R2_EXTENDED_REPEATABILITY: {Environment.I: 0.965, Environment.II: 0.960, Environment.III: 0.955},
    TestConditions.R3_LIMITED_REPRODUCIBILITY: {Environment.I: 0.955, Environment.II: 0.950, Environment.III: 0.945},
    TestConditions.LIMITED_REPRODUCIBILITY: {Environment.I: 0.945, Environment.II: 0.940, Environment.III: 0.935},
    TestConditions.FULL_REPRODUCIBILITY: {Environment.I: 0.930, Environment.II: 0.925, Environment.III: 0.920},
}
"""π∞: fraction of the population required within ±δ (reconstruction, see the module docstring)."""

WEIGHT_CRITERIA = (Criterion.GROSS_WEIGHT, Criterion.GROUP_OF_AXLES, Criterion.SINGLE_AXLE,
                   Criterion.AXLE_OF_GROUP)


@dataclass(frozen=True)
class Conditions:
    """The test conditions of a campaign (stated by the scenario or campaign)."""

    test: TestConditions = TestConditions.FULL_REPRODUCIBILITY
    environment: Environment = Environment.I
    alpha: float = ALPHA

    @classmethod
    def parse(cls, test: str = "R2", environment: str = "I", alpha: float = ALPHA) -> Conditions:
        try:
            tc = TestConditions(test)
        except ValueError:
            raise field_error(ScenarioError, "cost323.test_conditions", test,
                              f"must be one of {', '.join(c.value for c in TestConditions)}") from None
        try:
            env = Environment(environment)
        except ValueError:
            raise field_error(ScenarioError, "cost323.environment", environment,
                              f"must be one of {', '.join(e.value for e in Environment)}") from None
        if not 0 < alpha < 0.5:
            raise field_error(ScenarioError, "cost323.alpha", alpha, "must be in (0, 0.5)")
        return cls(tc, env, float(alpha))

    @property
    def pi_infinity(self) -> float:
        return PI_INFINITY[self.test][self.environment]

    def as_dict(self) -> dict[str, Any]:
        return {"test_conditions": self.test.value, "environment": self.environment.value,
                "confidence": 1 - self.alpha, "pi_infinity": self.pi_infinity}


def pi0(n: int, conditions: Conditions = Conditions()) -> float:
    """Required π0 for a sample of ``n`` (may exceed 1: no class possible)."""
    if n <= 0:
        return math.inf
    p = conditions.pi_infinity
    return p + float(ndtri(1 - conditions.alpha)) * math.sqrt(p * (1 - p) / n)


def min_sample_size(conditions: Conditions = Conditions()) -> int:
    """Smallest n with π0(n) ≤ 1 (all errors within δ then earn the class)."""
    p = conditions.pi_infinity
    u = float(ndtri(1 - conditions.alpha))
    return int(math.ceil(u * u * p / (1 - p) - 1e-12))


@dataclass(frozen=True)
class CriterionClass:
    """The classification of one criterion."""

    criterion: Criterion
    n: int
    mean: float
    std: float
    fraction_within: tuple[float, ...]  # achieved π per class of CLASSES
    pi0: float
    reached: str

    def as_dict(self) -> dict[str, Any]:
        return {"criterion": self.criterion.value, "n": self.n,
                "mean": self.mean if math.isfinite(self.mean) else None,
                "std": self.std if math.isfinite(self.std) else None,
                "pi": dict(zip(CLASSES, self.fraction_within)),
                "pi0": self.pi0 if math.isfinite(self.pi0) else None, "class": self.reached}


def classify_criterion(criterion: Criterion, errors_percent: Sequence[float],
                       conditions: Conditions = Conditions()) -> CriterionClass:
    """Class reached by ``errors_percent`` (±inf = a vehicle that counts as outside every
    tolerance: missed, failed, spurious, wrong axle count; NaN entries are dropped)."""
    e = np.asarray([x for x in errors_percent if not math.isnan(x)], dtype=np.float64)
    n = int(e.size)
    if n == 0:
        return CriterionClass(criterion, 0, math.nan, math.nan, (), math.inf, NOT_ASSESSED)
    fin = e[np.isfinite(e)]
    m = float(np.mean(fin)) if fin.size else math.nan
    s = float(np.std(fin, ddof=1)) if fin.size > 1 else math.nan
    req = pi0(n, conditions)
    fractions = tuple(float(np.mean(np.abs(e) <= d + 1e-9)) for d in TOLERANCES[criterion])
    reached = next((c for c, f in zip(CLASSES, fractions) if f >= req - 1e-12), WORST)
    return CriterionClass(criterion, n, m, s, fractions, req, reached)


def worst_class(classes: Sequence[str]) -> str:
    """The worst of several class names (``E`` beyond D(25))."""
    order = {c: i for i, c in enumerate((*CLASSES, WORST))}
    return max(classes, key=lambda c: order[c]) if classes else NOT_ASSESSED


def classify(errors: Mapping[Criterion, Sequence[float]], conditions: Conditions = Conditions(),
             criteria: Sequence[Criterion] = WEIGHT_CRITERIA,
             applicable: Sequence[Criterion] | None = None) -> tuple[str, list[CriterionClass]]:
    """Overall class and each criterion's classification. The overall class is the worst over
    ``criteria``; it is ``not assessed`` when one of them that is ``applicable`` (the truth has
    data for it; default: all of ``criteria``) is not assessed."""
    per = [classify_criterion(c, errors.get(c, ()), conditions) for c in Criterion]
    apply = set(criteria if applicable is None else applicable)
    if any(p.reached == NOT_ASSESSED for p in per if p.criterion in criteria and p.criterion in apply):
        return NOT_ASSESSED, per
    overall = worst_class([p.reached for p in per if p.criterion in criteria and p.n > 0])
    return overall, per


__all__ = ["ALPHA", "CLASSES", "NOT_ASSESSED", "PI_INFINITY", "TOLERANCES", "WEIGHT_CRITERIA", "WORST",
           "Conditions", "Criterion", "CriterionClass", "Environment", "TestConditions", "classify",
           "classify_criterion", "min_sample_size", "pi0", "worst_class"]
