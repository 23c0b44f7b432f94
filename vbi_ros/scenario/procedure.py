"""Solution procedures (VBI-2D ``Calc.Proc``) and how a scenario's run is dispatched.

* ``coupled`` (VBI-2D code 3, the default): vehicle and beam solved together every step —
  :func:`vbi_ros.core.simulate.simulate`.
* ``full_iteration`` (VBI-2D "FI", code 1) and ``step_iteration`` ("SSI", code 2): the
  vehicles and the beam integrated separately and iterated to convergence, over the whole
  event or within each step — ``vbi_ros.core.iterative.simulate_iterative``, imported only
  when asked for.

In moving-load mode (``solver.interaction: false``) there is nothing to iterate: every
procedure runs the coupled stepper's moving-load path.
"""

from __future__ import annotations

import enum
import importlib
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

from vbi_ros.core.simulate import SimulationConfig, SimulationResult, simulate
from vbi_ros.errors import ScenarioError, SolverError, field_error
from vbi_ros.scenario.budget import check_run
from vbi_ros.scenario.model import SolverModel

ITERATIVE_MODULE = "vbi_ros.core.iterative"

E = TypeVar("E", bound=enum.StrEnum)


class Procedure(enum.StrEnum):
    """The solution procedure (``solver.procedure``)."""

    COUPLED = "coupled"
    FULL_ITERATION = "full_iteration"
    STEP_ITERATION = "step_iteration"


class IterationCriterion(enum.StrEnum):
    """What the iterative procedures compare between iterations (``solver.iteration.criterion``):
    the bending moment over the whole beam (VBI-2D criterion 2) or the beam deflection
    under the wheels (criterion 1)."""

    BENDING_MOMENT = "bending_moment"
    DEFLECTION = "deflection"


@dataclass(frozen=True)
class ProcedureOptions:
    """Procedure and iteration options. ``tolerance`` is relative (the largest change between
    iterations divided by the largest value); ``max_iterations`` >= 1."""

    procedure: Procedure = Procedure.COUPLED
    tolerance: float = 1e-6
    max_iterations: int = 50
    criterion: IterationCriterion = IterationCriterion.BENDING_MOMENT

    def __post_init__(self) -> None:
        object.__setattr__(self, "procedure", _member(Procedure, self.procedure, "solver.procedure"))
        object.__setattr__(self, "criterion", _member(IterationCriterion, self.criterion,
                                                      "solver.iteration.criterion"))
        if not (isinstance(self.tolerance, (int, float)) and math.isfinite(self.tolerance)
                and self.tolerance > 0):
            raise field_error(ScenarioError, "solver.iteration.tolerance", self.tolerance,
                              "must be a finite number > 0 (relative)")
        if isinstance(self.max_iterations, bool) or not isinstance(self.max_iterations, int) \
                or self.max_iterations < 1:
            raise field_error(ScenarioError, "solver.iteration.max_iterations", self.max_iterations,
                              "must be an integer >= 1")


def _member(cls: type[E], value: object, field: str) -> E:
    try:
        return cls(str(value)) if isinstance(value, str) else cls(value)  # type: ignore[arg-type]
    except ValueError:
        allowed = ", ".join(repr(m.value) for m in cls)
        raise field_error(ScenarioError, field, value, f"must be one of {allowed}") from None


def procedure_options(solver: SolverModel) -> ProcedureOptions:
    """The :class:`ProcedureOptions` of a scenario's ``solver`` section."""
    it = solver.iteration
    return ProcedureOptions(Procedure(solver.procedure), it.tolerance, it.max_iterations,
                            IterationCriterion(it.criterion))


def _iterative_solver() -> Callable[..., object]:
    try:
        module = importlib.import_module(ITERATIVE_MODULE)
    except ModuleNotFoundError as exc:
        if exc.name not in (ITERATIVE_MODULE, "vbi_ros.core"):
            raise
        raise SolverError(f"solver.procedure: the iterative procedures need {ITERATIVE_MODULE}, "
                          "which this installation does not have yet; use 'coupled'") from None
    except ImportError:  # e.g. sys.modules entry set to None
        raise SolverError(f"solver.procedure: cannot import {ITERATIVE_MODULE}; use 'coupled'") from None
    fn = getattr(module, "simulate_iterative", None)
    if not callable(fn):
        raise SolverError(f"solver.procedure: {ITERATIVE_MODULE} has no simulate_iterative(); "
                          "use 'coupled'")
    return fn  # type: ignore[no-any-return]


def run_with_report(config: SimulationConfig,
                    procedure_options: ProcedureOptions = ProcedureOptions(),
                    progress: Callable[[int, int], None] | None = None,
                    ) -> tuple[SimulationResult, object | None]:
    """Run ``config`` with the chosen procedure; return the result and the iterative
    procedure's convergence report (``None`` for ``coupled`` and moving-load runs).

    The run's step count and memory are checked first (:func:`vbi_ros.scenario.budget.check_run`).
    ``progress`` is used by ``coupled`` only. The iterative procedures call
    ``simulate_iterative(config, procedure, tolerance, max_iterations, criterion)`` with
    ``procedure`` and ``criterion`` as :class:`enum.StrEnum` members (equal to their strings,
    e.g. ``"full_iteration"``, ``"bending_moment"``); it may return the result or
    ``(result, report)``.
    """
    opts = procedure_options
    iterative = opts.procedure is not Procedure.COUPLED and config.options.interaction
    check_run(config, iterative=iterative)  # steps and memory, before allocating anything
    if not iterative:
        return simulate(config, progress), None
    solver = _iterative_solver()
    out = solver(config, opts.procedure, opts.tolerance, opts.max_iterations, opts.criterion)
    if isinstance(out, tuple):
        result, report = out
        return result, report
    if not isinstance(out, SimulationResult):
        raise SolverError(f"solver.procedure: {ITERATIVE_MODULE}.simulate_iterative returned "
                          f"{type(out).__name__}, not a SimulationResult")
    return out, None


def run(config: SimulationConfig, procedure_options: ProcedureOptions = ProcedureOptions(),
        progress: Callable[[int, int], None] | None = None) -> SimulationResult:
    """Run ``config`` with the chosen procedure (see :func:`run_with_report`)."""
    return run_with_report(config, procedure_options, progress)[0]
