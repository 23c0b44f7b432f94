"""VBI-2D's "step-by-step iteration" (SSI, ``StepByStep_Iter``): iterate within every step.

In each time step with a wheel on the beam, the vehicle step, the tyre forces and the beam
step are iterated until the bending moment or the deflection under the wheels changes by
less than the tolerance (per step, :mod:`vbi_ros.core.iterative.convergence`), starting from
the constant-acceleration predictor of the beam (the first iteration is compared with it).
A step with no wheel on the beam advances the two subsystems independently (one iteration).

Initial state: by default vehicles and beam in static equilibrium with each other at t0,
iterated before the first step, zero velocities, accelerations from the equations of motion;
in VBI-2D-compatible mode the beam starts undeformed and at rest, the vehicles in equilibrium
on the undeformed road, all accelerations zero.

Units SI: t [s], displacements [m] positive up, tyre forces [N] positive pressing.
"""

from __future__ import annotations

import math

import numpy as np

from vbi_ros.core.iterative.convergence import ConvergenceCriterion, change_floor, measure, relative_change
from vbi_ros.core.iterative.integrator import split_states
from vbi_ros.core.iterative.output import Run
from vbi_ros.core.iterative.problem import FloatArray, Problem
from vbi_ros.core.iterative.report import IterationReport, IterativeProcedure
from vbi_ros.errors import SolverError


def step_iteration(problem: Problem, tol: float, max_it: int,
                   criterion: ConvergenceCriterion) -> tuple[Run, IterationReport]:
    """Vehicle step, forces and beam step iterated within every step until the relative
    change is below ``tol``; :class:`~vbi_ros.errors.SolverError` naming the step after
    ``max_it`` iterations or on divergence."""
    p = problem
    n_t, nb, nv = p.n_t, p.nb, p.nv
    dt = p.dt
    floor = change_floor(p, criterion)
    xb = np.empty((n_t, 3 * nb))
    xv = np.empty((n_t, 3 * nv))
    force = np.empty((n_t, p.kt.size))
    initial_its = 0
    if p.config.options.vbi2d_compatible:
        xb[0] = 0.0
        xv[0] = p.vehicle_x0_prescribed()
    else:
        xv[0], xb[0], initial_its = initial_equilibrium(p, tol, max_it, criterion, floor)
    w, wd = p.under_wheels_at(0, xb[0, :nb], xb[0, nb:2 * nb])
    force[0] = p.forces(xv[0, :nv], xv[0, nv:2 * nv], p.h[0] + w, p.h_rate[0] + wd)
    counts = np.zeros(n_t - 1, dtype=np.int64)
    worst = 0.0
    veh, bnm = p.veh, p.beam_nm
    zero_load = np.zeros(nb)
    for k in range(1, n_t):
        xb_prev, xv_prev = xb[k - 1], xv[k - 1]
        h, hd = p.h[k], p.h_rate[k]
        if not p.on_beam[k].any():
            # No wheel on the beam: the subsystems are independent, nothing to iterate.
            xv[k] = veh.step(xv_prev, p.road_input(h, hd))
            xb[k] = bnm.step(xb_prev, zero_load)
            force[k] = p.forces(xv[k, :nv], xv[k, nv:2 * nv], h, hd)
            counts[k - 1] = 1
            continue
        # Constant-acceleration predictor of the beam as the first guess.
        u_prev, v_prev, a_prev = xb_prev[:nb], xb_prev[nb:2 * nb], xb_prev[2 * nb:]
        u_g = u_prev + dt * v_prev + 0.5 * dt * dt * a_prev
        v_g = v_prev + dt * a_prev
        prev = measure(p, criterion, u_g, k)
        for it in range(1, max_it + 1):
            w, wd = p.under_wheels_at(k, u_g, v_g)
            z, zd = h + w, hd + wd
            xv_new = veh.step(xv_prev, p.road_input(z, zd))
            f = p.forces(xv_new[:nv], xv_new[nv:2 * nv], z, zd)
            xb_new = bnm.step(xb_prev, p.beam_load_at(k, f))
            u_g, v_g = xb_new[:nb], xb_new[nb:2 * nb]
            now = measure(p, criterion, u_g, k)
            change = relative_change(now, prev, floor)
            prev = now
            if change < tol:
                break
            if not math.isfinite(change):
                raise SolverError(f"step-by-step iteration diverged at t = {p.t[k]:.6g} s (step {k}), "
                                  f"iteration {it} (relative change {change}); use the coupled solver",
                                  step=k, t=float(p.t[k]), iteration=it, residual=change)
        else:
            raise SolverError(
                f"step-by-step iteration did not converge at t = {p.t[k]:.6g} s (step {k}) in "
                f"{max_it} iteration(s): last relative {criterion.value.replace('_', ' ')} change "
                f"{change:.3g} > tolerance {tol:g}; raise max_iterations or loosen the tolerance",
                step=k, t=float(p.t[k]), iteration=max_it, residual=change)
        counts[k - 1] = it
        worst = max(worst, change)
        xv[k], xb[k] = xv_new, xb_new
        w, wd = p.under_wheels_at(k, u_g, v_g)
        force[k] = p.forces(xv_new[:nv], xv_new[nv:2 * nv], h + w, hd + wd)
    ub, vb, ab = split_states(xb, nb)
    q, qd, qdd = split_states(xv, nv)
    top = int(counts.max(initial=1))
    report = IterationReport(IterativeProcedure.STEP_ITERATION, criterion, tol, top, worst, True,
                             float(counts.mean()) if counts.size else 1.0, top, counts, initial_its)
    return Run(ub, vb, ab, q, qd, qdd, force), report


def initial_equilibrium(problem: Problem, tol: float, max_it: int, criterion: ConvergenceCriterion,
                        floor: float) -> tuple[FloatArray, FloatArray, int]:
    """SSI start: static equilibrium of vehicles and beam at t0 by iteration, zero
    velocities, accelerations from the equations of motion. Returns the vehicle state
    (3 n_v,), the beam state (3 n_free,) and the iterations taken (0: no wheel on the beam)."""
    p = problem
    nb = p.nb
    u = np.zeros(nb)
    prev = measure(p, criterion, u, 0)
    if not p.on_beam[0].any():
        q0 = p.static_vehicles(p.h[0])
        xv0 = np.concatenate([q0, np.zeros(p.nv), p.vehicle_acceleration(q0, p.h[0], p.h_rate[0])])
        return xv0, np.zeros(3 * nb), 0
    for it in range(1, max_it + 1):  # noqa: B007 - the count is returned after the loop
        w, _ = p.under_wheels_at(0, u, np.zeros(nb))
        z = p.h[0] + w
        q0 = p.static_vehicles(z)
        u = p.beam.static_solve(p.beam_load_at(0, p.static_forces(q0, z)))
        now = measure(p, criterion, u, 0)
        change = relative_change(now, prev, floor)
        prev = now
        if change < tol:
            break
    else:
        raise SolverError(
            f"step-by-step iteration did not converge for the static equilibrium at t = {p.t[0]:.6g} s "
            f"in {max_it} iteration(s): last relative change {change:.3g} > tolerance {tol:g}",
            step=0, t=float(p.t[0]), iteration=max_it, residual=change)
    w, wd = p.under_wheels_at(0, u, np.zeros(nb))
    z, zd = p.h[0] + w, p.h_rate[0] + wd
    xv0 = np.concatenate([q0, np.zeros(p.nv), p.vehicle_acceleration(q0, z, zd)])
    f0 = p.forces(q0, np.zeros(p.nv), z, zd)
    a0 = np.linalg.solve(p.beam.mass, p.beam_load_at(0, f0) - p.beam.stiffness @ u)
    return xv0, np.concatenate([u, np.zeros(nb), a0]), it


__all__ = ["initial_equilibrium", "step_iteration"]
