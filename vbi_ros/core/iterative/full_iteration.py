"""VBI-2D's "full simulation iteration" (FI, ``Full_Sim_Iter``): iterate whole runs.

Every pass runs all the vehicles over the whole time grid (before, on and after the bridge)
on the surface of the previous pass (the undeformed beam on the first), then the beam over
the whole grid under the resulting tyre forces, until the bending moment or the deflection
under the wheels changes by less than the tolerance between two passes (maxima over the
whole run, :mod:`vbi_ros.core.iterative.convergence`; the first pass is compared with the
undeformed beam).

Initial state: by default vehicles and beam in static equilibrium with each other at t0,
iterated inside every pass (the vehicles on the last pass's surface, the beam under their
static tyre forces), zero velocities, accelerations from the equations of motion; in
VBI-2D-compatible mode the beam starts undeformed and at rest, the vehicles in equilibrium
on the undeformed road, all accelerations zero.

Units SI: displacements [m] positive up, tyre forces [N] positive pressing.
"""

from __future__ import annotations

import math

import numpy as np

from vbi_ros.core.iterative.convergence import ConvergenceCriterion, change_floor, measure, relative_change
from vbi_ros.core.iterative.integrator import split_states
from vbi_ros.core.iterative.output import Run
from vbi_ros.core.iterative.problem import Problem
from vbi_ros.core.iterative.report import IterationReport, IterativeProcedure
from vbi_ros.errors import SolverError


def full_iteration(problem: Problem, tol: float, max_it: int,
                   criterion: ConvergenceCriterion) -> tuple[Run, IterationReport]:
    """Whole runs of the vehicles on the last beam, then the beam, until the relative
    change is below ``tol``; :class:`~vbi_ros.errors.SolverError` after ``max_it`` passes or
    on divergence."""
    p = problem
    vbi2d = p.config.options.vbi2d_compatible
    n_t, nb = p.n_t, p.nb
    u, v = np.zeros((n_t, nb)), np.zeros((n_t, nb))  # first pass: undeformed beam
    prev = measure(p, criterion, u)
    floor = change_floor(p, criterion)
    history: list[float] = []
    xv0_fixed = p.vehicle_x0_prescribed() if vbi2d else None
    xb0_fixed = np.zeros(3 * nb) if vbi2d else None
    for it in range(1, max_it + 1):
        w, wd = p.under_wheels(u, v)
        z, zd = p.h + w, p.h_rate + wd
        if xv0_fixed is None:
            q0 = p.static_vehicles(z[0])
            xv0 = np.concatenate([q0, np.zeros(p.nv), p.vehicle_acceleration(q0, z[0], zd[0])])
        else:
            xv0 = xv0_fixed
        xv = p.veh.run(xv0, p.road_input(z, zd))
        q, qd, qdd = split_states(xv, p.nv)
        force = p.forces(q, qd, z, zd)
        loads = p.beam_loads(force)
        if xb0_fixed is None:
            xb0 = p.beam_initial(p.beam_load_at(0, p.static_forces(q[0], z[0])), loads[0])
        else:
            xb0 = xb0_fixed
        ub, vb, ab = split_states(p.beam_nm.run(xb0, loads), nb)
        now = measure(p, criterion, ub)
        change = relative_change(now, prev, floor)
        history.append(change)
        if not math.isfinite(change):
            raise SolverError(f"full-simulation iteration diverged at iteration {it} "
                              f"(relative change {change}); the interaction is too strong for FI, "
                              "use the coupled solver", iteration=it, residual=change)
        u, v, prev = ub, vb, now
        if change < tol:
            break
    else:
        raise SolverError(
            f"full-simulation iteration did not converge in {max_it} iteration(s): last relative "
            f"{criterion.value.replace('_', ' ')} change {history[-1]:.3g} > tolerance {tol:g}; "
            "raise max_iterations or loosen the tolerance", iteration=max_it, residual=history[-1])
    # Outputs: forces from the final vehicles on the final beam.
    w, wd = p.under_wheels(ub, vb)
    force = p.forces(q, qd, p.h + w, p.h_rate + wd)
    report = IterationReport(IterativeProcedure.FULL_ITERATION, criterion, tol, it, change, True,
                             float(it), it, np.zeros(0, dtype=np.int64), 0, tuple(history))
    return Run(ub, vb, ab, q, qd, qdd, force), report


__all__ = ["full_iteration"]
