"""Which iterative procedure solves the interaction, and how a run of it converged.

:class:`IterativeProcedure` names VBI-2D's two iteration schemes (the scenario's
``solver.procedure``); :class:`IterationReport` is what :func:`~vbi_ros.core.iterative.simulate_iterative`
returns beside the result. Relative changes are dimensionless (see
:mod:`vbi_ros.core.iterative.convergence`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from vbi_ros.core.iterative.convergence import ConvergenceCriterion


class IterativeProcedure(Enum):
    """Which iteration scheme solves the interaction."""

    FULL_ITERATION = "full_iteration"
    """VBI-2D "Full_Sim_Iter" (FI): iterate whole runs of vehicles, then beam."""
    STEP_ITERATION = "step_iteration"
    """VBI-2D "StepByStep_Iter" (SSI): iterate within every time step."""


@dataclass(frozen=True)
class IterationReport:
    """How an iterative run converged.

    ``iterations``: FI whole-run passes; SSI the largest number of iterations any time step
    needed; 1 in moving-load mode. ``step_iterations`` (SSI, (n_t − 1,)): iterations of each
    time step (FI: empty). ``mean_step_iterations``/``max_step_iterations``: their mean and
    maximum (FI: the pass count). ``initial_iterations``: SSI iterations of the static
    equilibrium at t = 0 (0 when the initial state is prescribed; FI iterates it within
    every pass). ``relative_change``: the final relative change (SSI: the largest final
    change of any step). ``history``: FI relative change after each pass.
    """

    procedure: IterativeProcedure
    criterion: ConvergenceCriterion
    tolerance: float
    iterations: int
    relative_change: float
    converged: bool
    mean_step_iterations: float
    max_step_iterations: int
    step_iterations: NDArray[np.int64] = field(compare=False, repr=False)
    initial_iterations: int = 0
    history: tuple[float, ...] = ()


__all__ = ["IterationReport", "IterativeProcedure"]
