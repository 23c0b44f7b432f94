"""What the iterative procedures compare between two iterations, and when they stop.

Convergence is **relative** (VBI-2D's absolute 1e-6 N·m is not): with
:attr:`ConvergenceCriterion.BENDING_MOMENT` the change of the nodal bending moment [N·m]
between two iterations, max|BM_i − BM_{i−1}| / max(max|BM_i|, floor); with
:attr:`ConvergenceCriterion.DEFLECTION` the same on the beam deflection [m] under the wheels
(positive up). The floor is :data:`RELATIVE_FLOOR` times the largest quasi-static value of
the run, so that an unloaded or nearly unloaded bridge does not chase round-off.
"""

from __future__ import annotations

from enum import Enum
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from vbi_ros.core.iterative.problem import Problem

FloatArray = NDArray[np.float64]

RELATIVE_FLOOR = 1e-12
"""The denominator of the relative change is at least this times the largest quasi-static
value of the run (bending moment or deflection under the static wheel loads)."""


class ConvergenceCriterion(Enum):
    """Which quantity must stop changing between iterations."""

    BENDING_MOMENT = "bending_moment"
    """Nodal bending moment of the beam (VBI-2D criterion 2, its default)."""
    DEFLECTION = "deflection"
    """Beam deflection under the wheels (VBI-2D criterion 1)."""


def measure(problem: Problem, criterion: ConvergenceCriterion, u: FloatArray,
            k: int | None = None) -> FloatArray:
    """The compared quantity of free-DOF beam displacements ``u``: BM [N·m] (…, n_nodes) or
    deflection under the wheels [m] (…, W); the whole grid (u (n_t, n_free)) when ``k`` is
    None, else sample ``k`` (u (n_free,))."""
    if criterion == ConvergenceCriterion.BENDING_MOMENT:
        return np.asarray(u @ problem.bm_matrix, dtype=np.float64)
    if k is None:
        return np.asarray(np.einsum("twj,twj->tw", problem.shape, problem.extend(u).reshape(-1)[problem.flat]),
                          dtype=np.float64)
    return np.asarray(np.einsum("wj,wj->w", problem.shape[k], np.append(u, 0.0)[problem.dofs[k]]),
                      dtype=np.float64)


def change_floor(problem: Problem, criterion: ConvergenceCriterion) -> float:
    """The least denominator of the relative change: :data:`RELATIVE_FLOOR` times the run's
    largest quasi-static BM [N·m] or deflection [m] (and never 0)."""
    if criterion == ConvergenceCriterion.BENDING_MOMENT:
        scale = float(np.max(np.abs(problem.bm_static), initial=0.0))
    else:
        scale = float(np.max(np.abs(problem.disp_static[:, 0::2]), initial=0.0))
    return max(RELATIVE_FLOOR * scale, 1e-300)


def relative_change(new: FloatArray, old: FloatArray, floor: float) -> float:
    """max|new − old| / max(max|new|, floor); 0 for empty arrays."""
    if new.size == 0:
        return 0.0
    return float(np.max(np.abs(new - old)) / max(float(np.max(np.abs(new))), floor))


__all__ = ["RELATIVE_FLOOR", "ConvergenceCriterion", "change_floor", "measure", "relative_change"]
