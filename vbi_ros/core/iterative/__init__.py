"""Iterative solution procedures of the vehicle–bridge problem: VBI-2D's "full simulation
iteration" (FI) and "step-by-step iteration" (SSI), as independent checks of the coupled
solution of :func:`vbi_ros.core.simulate.simulate`.

Both procedures split the coupled problem into its two subsystems and iterate between them
until the interaction is consistent:

* the vehicles (block-diagonal M_v, C_v, K_v, all of them at once) ride on a given surface
  z_k = h + N_k·w under each wheel k, with ż_k = ḣ + N_k·ẇ + v·N'_k·w (the last,
  speed-times-slope term only with ``include_slope_term``); their road input is
  Rᵀ(k_t∘z + c_t∘ż);
* the tyre forces, positive pressing on the road, are
  f_k = P_k − k_t(r_k·q − z_k) − c_t(r_k·q̇ − ż_k) (P = static wheel load);
* the beam (free DOFs, Rayleigh damping) carries the moving loads −N_kᵀ f_k, distributed to
  the nodes with the Hermite shape functions (consistent loads).

Both subsystems are integrated with the same Newmark-β scheme as the coupled solver
(:mod:`vbi_ros.core.newmark`, constant effective matrices factored once), on the same time
grid and with the same contact data (:mod:`vbi_ros.core.contact`: wheel positions, profile h
and its secant rate ḣ, the coupling speed) and the same initial state, so that the converged
iteration reproduces the coupled result to the iteration tolerance. The equations of the
subsystems are this package's own, not the coupled stepper's, on purpose: an independent check.

:attr:`IterativeProcedure.FULL_ITERATION` (FI) iterates whole runs: every vehicle over the
whole time grid (before, on and after the bridge) on the surface of the previous pass (the
undeformed beam on the first), then the beam over the whole grid under the resulting
forces. :attr:`IterativeProcedure.STEP_ITERATION` (SSI) iterates vehicle step, tyre forces and
beam step within every time step, starting from the constant-acceleration predictor of the
beam.

Initial state, as the coupled solver's: by default the beam and the vehicles are in static
equilibrium with each other at t = 0 (iterated like the rest: FI inside every pass, SSI
before the first step) with zero velocities and accelerations from the equations of motion;
with ``vbi2d_compatible`` the beam starts undeformed and at rest, the vehicles in equilibrium
on the undeformed road, all accelerations zero. With ``interaction=False`` (moving-load mode)
there is nothing to iterate: the vehicles ride on the rigid road and their tyre forces load
the beam, which starts from the static solution of the first forces (one pass, reported as
one iteration).

Convergence is **relative** (VBI-2D's absolute 1e-6 N·m is not): with
:attr:`ConvergenceCriterion.BENDING_MOMENT` the change of the nodal bending moment between
two iterations, max|BM_i − BM_{i−1}| / max(max|BM_i|, floor); with
:attr:`ConvergenceCriterion.DEFLECTION` the same on the beam deflection under the wheels.
FI takes the maxima over the whole run (its first pass is compared with the undeformed
beam); SSI per time step (its first iteration is compared with the predictor). The floor is
:data:`RELATIVE_FLOOR` times the largest quasi-static value of the run, so that an unloaded
or nearly unloaded bridge does not chase round-off. Non-convergence raises
:class:`~vbi_ros.errors.SolverError`; a result is never returned silently unconverged.

Units SI: x [m], t [s], displacements [m] positive up, rotations [rad], forces [N] (tyre
forces positive pressing), bending moment [N·m] (sagging positive, EI·w'').

Modules: :mod:`~vbi_ros.core.iterative.solve` (the entry point),
:mod:`~vbi_ros.core.iterative.report` (procedure names and the iteration report),
:mod:`~vbi_ros.core.iterative.convergence` (criteria and the relative change),
:mod:`~vbi_ros.core.iterative.problem` (assembly of the two subsystems and the contact data),
:mod:`~vbi_ros.core.iterative.integrator` (a subsystem's Newmark-β integrator),
:mod:`~vbi_ros.core.iterative.full_iteration`, :mod:`~vbi_ros.core.iterative.step_iteration`,
:mod:`~vbi_ros.core.iterative.moving_loads` (the schemes) and
:mod:`~vbi_ros.core.iterative.output` (the solution in :func:`~vbi_ros.core.simulate.simulate`'s
layout).

``DENSE_STATE_MAX_DOFS`` is re-exported for reading; the integrator reads its own
(``vbi_ros.core.iterative.integrator.DENSE_STATE_MAX_DOFS``), which is the one to change.
"""

from vbi_ros.core.iterative.convergence import RELATIVE_FLOOR, ConvergenceCriterion
from vbi_ros.core.iterative.integrator import DENSE_STATE_MAX_DOFS
from vbi_ros.core.iterative.report import IterationReport, IterativeProcedure
from vbi_ros.core.iterative.solve import simulate_iterative

__all__ = [
    "DENSE_STATE_MAX_DOFS", "RELATIVE_FLOOR", "ConvergenceCriterion", "IterationReport",
    "IterativeProcedure", "simulate_iterative",
]
