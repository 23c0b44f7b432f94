"""The entry point of the iterative procedures: :func:`simulate_iterative`.

Checks the arguments (scenario-layer names in the errors), assembles the
:class:`~vbi_ros.core.iterative.problem.Problem` and runs the chosen scheme, or the
moving-load pass when ``interaction`` is off. BLAS runs single-threaded: the subsystems are
small and advanced one step at a time.
"""

from __future__ import annotations

import math
from typing import TypeVar

import numpy as np

from vbi_ros.core.iterative.convergence import ConvergenceCriterion
from vbi_ros.core.iterative.full_iteration import full_iteration
from vbi_ros.core.iterative.moving_loads import moving_loads
from vbi_ros.core.iterative.output import to_result
from vbi_ros.core.iterative.problem import Problem
from vbi_ros.core.iterative.report import IterationReport, IterativeProcedure
from vbi_ros.core.iterative.step_iteration import step_iteration
from vbi_ros.core.simulate import SimulationConfig, SimulationResult
from vbi_ros.core.threads import single_blas_thread
from vbi_ros.errors import ScenarioError, field_error


def simulate_iterative(config: SimulationConfig, procedure: IterativeProcedure,
                       tolerance: float = 1e-6, max_iterations: int = 50,
                       criterion: ConvergenceCriterion = ConvergenceCriterion.BENDING_MOMENT,
                       ) -> tuple[SimulationResult, IterationReport]:
    """Solve the event of ``config`` by iteration and return the same outputs as
    :func:`~vbi_ros.core.simulate.simulate` and how the iteration went.

    ``procedure`` and ``criterion`` may also be given by value (``"full_iteration"``,
    ``"bending_moment"``, ...). ``tolerance``: relative change below which the iteration has
    converged (:mod:`vbi_ros.core.iterative.convergence`); ``max_iterations``: FI passes, or
    SSI iterations per time step, before :class:`~vbi_ros.errors.SolverError` is raised.
    """
    procedure = _member(IterativeProcedure, procedure, "solver.procedure")
    criterion = _member(ConvergenceCriterion, criterion, "solver.iteration.criterion")
    if not (isinstance(tolerance, (int, float)) and math.isfinite(tolerance) and tolerance > 0):
        raise field_error(ScenarioError, "solver.iteration.tolerance", tolerance,
                          "must be a finite relative change > 0 (e.g. 1e-8)")
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, int) or max_iterations < 1:
        raise field_error(ScenarioError, "solver.iteration.max_iterations", max_iterations,
                          "must be an integer >= 1")
    with single_blas_thread():
        problem = Problem.build(config)
        if not config.options.interaction:
            run = moving_loads(problem)
            n_steps = problem.n_t - 1
            report = IterationReport(procedure, criterion, float(tolerance), 1, 0.0, True, 1.0, 1,
                                     np.ones(n_steps if procedure == IterativeProcedure.STEP_ITERATION else 0,
                                             dtype=np.int64))
        elif procedure == IterativeProcedure.FULL_ITERATION:
            run, report = full_iteration(problem, float(tolerance), max_iterations, criterion)
        else:
            run, report = step_iteration(problem, float(tolerance), max_iterations, criterion)
        return to_result(problem, run), report


_E = TypeVar("_E", IterativeProcedure, ConvergenceCriterion)


def _member(cls: type[_E], value: object, name: str) -> _E:
    """``value`` as a member of ``cls``: a member, or anything equal to a member's value
    (e.g. the string ``"full_iteration"`` or the scenario layer's string enums)."""
    try:
        return cls(value)
    except ValueError:
        allowed = ", ".join(repr(m.value) for m in cls)
        raise field_error(ScenarioError, name, value, f"must be one of {allowed}") from None


__all__ = ["simulate_iterative"]
