"""Time stepper of the coupled vehicle–bridge system: advance one dt at a time.

:class:`CoupledStepper` holds the state — time t [s], beam free-DOF displacement [m, rad],
velocity and acceleration, and each vehicle's DOFs relative to its static equilibrium — and
advances it with the implicit Newmark scheme (:mod:`vbi_ros.core.newmark`) on the coupled
equations (:mod:`vbi_ros.core.step_solvers`). Vehicles can be added or removed between
steps; a vehicle off the bridge rides on the rigid road profile.

Initial state (``vbi2d_compatible=False``, the default): the beam and all vehicles start in
static equilibrium with each other at t = 0 (a vehicle standing on the bridge deflects it),
with zero velocities and accelerations from the equations of motion. With
``vbi2d_compatible=True`` the conventions of VBI-2D are reproduced instead: the beam starts
undeformed and at rest whatever stands on it, vehicles start in equilibrium on the undeformed
road, all accelerations start at zero, the coupling speed of a step is the speed at its
start (position and profile are taken at its end), the profile rate at t = 0 is zero (B25: the
first column of dh/dt is 0), and a wheel counts as on the bridge by VBI-2D's exact test
0 <= x <= Lb (B11).

Time: by default each step ends at t + dt. Given ``times`` (a fixed grid such as VBI-2D's
linspace, :func:`vbi_ros.core.simulate.time_grid`), step k ends exactly at ``times[k + 1]``,
so that the wheel positions follow from the grid times and are not accumulated step by step.

Solvers (``StepperOptions.solver``): :attr:`SolverKind.FAST` (default) runs each
:meth:`CoupledStepper.advance` batch in the compiled kernel of :mod:`vbi_ros.core.kernel` on
contact data precomputed for the whole batch; :attr:`SolverKind.REFERENCE` takes one Python
step at a time with the assemble-and-solve :class:`~vbi_ros.core.step_solvers.ReferenceSolver`
(the independent check). Both give the same states to round-off.

Contact (``StepperOptions.contact``, :class:`~vbi_ros.core.contact.ContactModel`): the
default ``LINEAR`` tyre is VBI-2D's bilateral spring–damper (its force may go negative; the
runs are bit-identical to those before the option existed). ``UNILATERAL`` adds a per-step
active-set check on the fast path: a batch is first run linearly in the kernel and accepted
up to the first step with a negative contact force; from there steps are taken one at a time.
In such a step a wheel whose force would be negative is **released** and the step re-solved
(repeated until no engaged wheel is in tension; a wheel released within a step stays
released for that step), and a released wheel **re-engages** at the start of a step whose
trial solution puts it on or below the surface (gap g = r·q − z − P/k_t ≤ 0, z the road +
bridge surface under it, :func:`~vbi_ros.core.contact.wheel_gap`). A released wheel
carries exactly 0 N, puts nothing on the bridge and is flagged in ``VehicleBatch.wheel_airborne``.
The release is exact within the Newmark scheme: the implicit step enforces the equations of
motion at the end of the step only, so the released wheel is given a virtual rigid road
(off the bridge, ḣ = 0) whose height is solved for (affine, from |R| + 1 kernel calls) so that
its tyre force at the end of the step is zero — the same equations as with the tyre removed.
Once no wheel is released the linear batch run resumes. The reference solver and the
iterative procedures have no unilateral mode (a :class:`~vbi_ros.errors.ScenarioError`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from vbi_ros.core.beam import BeamModel
from vbi_ros.core.contact import (
    ContactBatch,
    ContactModel,
    VehicleContacts,
    batch_contacts,
    contact_forces,
    vehicle_contacts,
    wheel_gap,
)
from vbi_ros.core.motion import Motion
from vbi_ros.core.newmark import NewmarkConstants
from vbi_ros.core.profile import RoadProfile
from vbi_ros.core.step_solvers import FastBatch, FastSolver, ReferenceSolver, SolverKind, StepInput, VehicleSet
from vbi_ros.core.vehicle import VehicleModel
from vbi_ros.errors import ScenarioError, SolverError, field_error

FloatArray = NDArray[np.float64]

FAST_CHUNK = 2048
"""Steps per kernel call when :meth:`CoupledStepper.run` runs many steps."""


@dataclass(frozen=True)
class StepperOptions:
    """Integration options. ``dt`` [s]; Newmark ``gamma``, ``beta``;
    ``include_slope_term``: keep the speed × beam-slope (v·N') contact terms."""

    dt: float
    gamma: float = 0.5
    beta: float = 0.25
    include_slope_term: bool = True
    vbi2d_compatible: bool = False
    solver: SolverKind = SolverKind.FAST
    interaction: bool = True
    contact: ContactModel = ContactModel.LINEAR

    def __post_init__(self) -> None:
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise field_error(ScenarioError, "solver.dt", self.dt, "must be a finite time step > 0 s")
        if not (self.gamma >= 0.5 and self.beta >= 0.25 * (0.5 + self.gamma) ** 2 - 1e-12):
            raise field_error(ScenarioError, "solver.newmark", (self.gamma, self.beta),
                              "needs gamma >= 0.5 and beta >= (gamma + 0.5)²/4 for unconditional stability")
        if not isinstance(self.contact, ContactModel):
            raise field_error(ScenarioError, "solver.contact", self.contact,
                              "must be one of " + ", ".join(c.value for c in ContactModel))
        if self.contact == ContactModel.UNILATERAL and self.solver != SolverKind.FAST:
            raise field_error(ScenarioError, "solver.contact", self.contact.value,
                              "unilateral contact runs on the fast solver only; set solver.solver: fast")


@dataclass
class VehicleState:
    """A vehicle in the event and its state (DOFs relative to static equilibrium)."""

    vehicle_id: int
    name: str
    model: VehicleModel
    motion: Motion
    q: FloatArray
    qd: FloatArray
    qdd: FloatArray
    contacts: VehicleContacts | None = None
    contact_force: FloatArray = field(default_factory=lambda: np.zeros(0))
    airborne: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))
    """Wheels released by the unilateral contact (n_wheels,); all False in linear mode."""

    def has_left(self, beam_length: float, t: float) -> bool:
        """True once every wheel is past the far end of the bridge."""
        x = float(self.motion.position(t)) - int(self.motion.direction) * self.model.wheelbase
        return x > beam_length if int(self.motion.direction) > 0 else x < 0.0


@dataclass(frozen=True)
class VehicleBatch:
    """One vehicle over a batch of steps: DOFs (n, n_dof); wheel data (n, n_wheels)."""

    q: FloatArray
    qd: FloatArray
    qdd: FloatArray
    wheel_x: FloatArray
    wheel_profile: FloatArray
    wheel_on_beam: NDArray[np.bool_]
    contact_force: FloatArray
    wheel_airborne: NDArray[np.bool_] | None = None
    """(n, n_wheels): wheels released by the unilateral contact (0 N); ``None``: not recorded."""

    @classmethod
    def empty(cls, n: int, n_dof: int, n_wheels: int) -> VehicleBatch:
        return cls(np.empty((n, n_dof)), np.empty((n, n_dof)), np.empty((n, n_dof)),
                   np.empty((n, n_wheels)), np.empty((n, n_wheels)),
                   np.zeros((n, n_wheels), dtype=bool), np.empty((n, n_wheels)),
                   np.zeros((n, n_wheels), dtype=bool))

    def store(self, k: int, st: VehicleState) -> None:
        assert st.contacts is not None
        self.q[k], self.qd[k], self.qdd[k] = st.q, st.qd, st.qdd
        self.wheel_x[k] = st.contacts.x
        self.wheel_profile[k] = st.contacts.h
        self.wheel_on_beam[k] = st.contacts.on_beam
        self.contact_force[k] = st.contact_force
        if self.wheel_airborne is not None and st.airborne.size == self.wheel_airborne.shape[1]:
            self.wheel_airborne[k] = st.airborne


@dataclass(frozen=True)
class StepBatch:
    """States after each step of a batch: times ``t`` (n,), beam free-DOF displacement,
    velocity, acceleration (n, n_free), and each vehicle's :class:`VehicleBatch` by id."""

    t: FloatArray
    beam_u: FloatArray
    beam_v: FloatArray
    beam_a: FloatArray
    vehicles: dict[int, VehicleBatch]


class CoupledStepper:
    """Advance the coupled vehicle–bridge system with :meth:`advance` (a batch of steps),
    :meth:`step` or :meth:`run`."""

    def __init__(self, beam: BeamModel, profile: RoadProfile, options: StepperOptions,
                 t0: float = 0.0, times: FloatArray | None = None) -> None:
        self.beam = beam
        self.profile = profile
        self.options = options
        self.newmark = NewmarkConstants(options.dt, options.gamma, options.beta)
        self._fast: FastSolver | None = None
        self._reference: ReferenceSolver | None = None
        if options.solver == SolverKind.FAST:
            self._fast = FastSolver(beam, self.newmark)
        else:
            self._reference = ReferenceSolver(beam, self.newmark)
        self._grid: FloatArray | None = None
        if times is not None:
            grid = np.asarray(times, dtype=np.float64)
            if grid.ndim != 1 or grid.size < 1 or float(grid[0]) != t0 or np.any(np.diff(grid) <= 0):
                first = grid.flat[0] if grid.size else None
                raise field_error(SolverError, "times", f"{grid.size} samples from {first}",
                                  f"must be a strictly increasing 1-D grid starting at t0 = {t0}")
            self._grid = grid
        self.t = t0
        self.step_index = 0
        nb = beam.n_free
        self.beam_u = np.zeros(nb)
        self.beam_v = np.zeros(nb)
        self.beam_a = np.zeros(nb)
        self._vehicles: dict[int, VehicleState] = {}
        self._next_id = 0
        self._started = False

    # ------------------------------------------------------------------ vehicles
    @property
    def vehicles(self) -> list[VehicleState]:
        """Vehicles in the event, in the order they were added."""
        return list(self._vehicles.values())

    def vehicle(self, vehicle_id: int) -> VehicleState:
        return self._vehicles[vehicle_id]

    def add_vehicle(self, model: VehicleModel, motion: Motion, name: str | None = None) -> int:
        """Add a vehicle; returns its id. Before the first step it joins the initial static
        equilibrium; later it starts in equilibrium on the current surface under its wheels
        (its weight reaches the bridge at once if it is placed on it)."""
        vid = self._next_id
        self._next_id += 1
        n = model.n_dof
        state = VehicleState(vid, name or f"vehicle{vid}", model, motion,
                             np.zeros(n), np.zeros(n), np.zeros(n),
                             airborne=np.zeros(model.n_wheels, dtype=bool))
        self._vehicles[vid] = state
        if self._started:
            con = self._contacts(state, self.t, self.t)
            z = self._surface(con)
            state.q = _solve(model.stiffness, model.wheel_rows.T @ (model.tyre_stiffness * z))
            state.contacts = con
            state.contact_force = self._forces(state)
        return vid

    def remove_vehicle(self, vehicle_id: int) -> VehicleState:
        """Remove a vehicle from the event and return its final state."""
        state = self._vehicles.pop(vehicle_id)
        if self._fast is not None:
            self._fast.forget(state.model)
        return state

    # ------------------------------------------------------------------ stepping
    def start(self) -> None:
        """Set the initial state (see the module docstring). Called by the first step."""
        if self._started:
            return
        for st in self._vehicles.values():
            st.contacts = self._contacts(st, self.t, self.t)
            if self.options.vbi2d_compatible:  # B25: dh/dt starts at 0
                st.contacts = replace(st.contacts, h_rate=np.zeros_like(st.contacts.h_rate))
        if not self.options.interaction:
            for st in self._vehicles.values():
                m = st.model
                st.q = np.linalg.solve(m.stiffness, m.wheel_rows.T @ (m.tyre_stiffness * st.contacts.h))  # type: ignore[union-attr]
                st.contact_force = self._forces(st)
            self.beam_u = self.beam.static_solve(self._moving_loads(self.vehicles))
        elif self.options.vbi2d_compatible:
            for st in self._vehicles.values():
                m = st.model
                st.q = np.linalg.solve(m.stiffness, m.wheel_rows.T @ (m.tyre_stiffness * st.contacts.h))  # type: ignore[union-attr]
        else:
            self._static_equilibrium()
        for st in self._vehicles.values():
            st.contact_force = self._forces(st)
        self._started = True

    def step(self) -> None:
        """Advance the state by one time step ``dt``."""
        if self._fast is not None:
            self.advance(1)
        else:
            self._reference_step()

    def run(self, n_steps: int) -> None:
        """Advance ``n_steps`` steps."""
        if self._fast is not None:
            done = 0
            while done < n_steps:
                n = min(FAST_CHUNK, n_steps - done)
                self.advance(n)
                done += n
            return
        for _ in range(n_steps):
            self._reference_step()

    def advance(self, n_steps: int) -> StepBatch:
        """Advance ``n_steps`` steps and return the state after each of them.

        The vehicle set must not change during the batch (add or remove vehicles between
        batches). Arrays are (n_steps, ...) in the order of the steps.
        """
        n = max(int(n_steps), 0)
        if not self._started:
            self.start()
        if self._fast is not None:
            return self._advance_fast(self._fast, n)
        nb = self.beam.n_free
        t = np.empty(n)
        bu, bv, ba = np.empty((n, nb)), np.empty((n, nb)), np.empty((n, nb))
        recs = {st.vehicle_id: VehicleBatch.empty(n, st.model.n_dof, st.model.n_wheels)
                for st in self._vehicles.values()}
        for k in range(n):
            self._reference_step()
            t[k] = self.t
            bu[k], bv[k], ba[k] = self.beam_u, self.beam_v, self.beam_a
            for st in self._vehicles.values():
                recs[st.vehicle_id].store(k, st)
        return StepBatch(t, bu, bv, ba, recs)

    def _advance_fast(self, fast: FastSolver, n: int) -> StepBatch:
        """``n`` steps in one call of the compiled kernel."""
        opts = self.options
        states = self.vehicles
        times = self._step_times(n)
        con = batch_contacts(self.beam, self.profile, [(st.model, st.motion) for st in states], times,
                             coupling_at_start=opts.vbi2d_compatible, strict_ends=opts.vbi2d_compatible)
        vset = fast.vehicle_set([st.model for st in states])

        def stacked(attr: str) -> FloatArray:
            return np.concatenate([getattr(st, attr) for st in states] or [np.zeros(0)])

        beam_state = (self.beam_u, self.beam_v, self.beam_a)
        vehicle_state = (stacked("q"), stacked("qd"), stacked("qdd"))
        air: NDArray[np.bool_] | None = None
        if opts.contact == ContactModel.UNILATERAL:
            released = np.concatenate([st.airborne for st in states] or [np.zeros(0, dtype=bool)])
            out, air = self._unilateral_batch(fast, vset, con, beam_state, vehicle_state, released)
        else:
            out = fast.advance(vset, con, beam_state, vehicle_state, opts.include_slope_term, opts.interaction)
        last = n - 1 if out.failed < 0 else out.failed
        recs: dict[int, VehicleBatch] = {}
        if last >= 0:
            self.t = float(times[last + 1])
            self.step_index += last + 1
            self.beam_u, self.beam_v, self.beam_a = (a[last].copy() for a in (out.beam_u, out.beam_v, out.beam_a))
        for i, st in enumerate(states):
            dof = slice(int(vset.offsets[i]), int(vset.offsets[i + 1]))
            lo, hi = int(vset.wheel_offsets[i]), int(vset.wheel_offsets[i + 1])
            if last >= 0:
                st.q, st.qd, st.qdd = (a[last, dof].copy() for a in (out.q, out.qd, out.qdd))
                st.contacts = con.vehicle(last, lo, hi, int(st.motion.direction))
                st.contact_force = out.force[last, lo:hi].copy()
                if air is not None:
                    st.airborne = air[last, lo:hi].copy()
            recs[st.vehicle_id] = VehicleBatch(out.q[:, dof], out.qd[:, dof], out.qdd[:, dof],
                                               con.x[:, lo:hi], con.h[:, lo:hi], con.on_beam[:, lo:hi],
                                               out.force[:, lo:hi],
                                               air[:, lo:hi] if air is not None else np.zeros((n, hi - lo), dtype=bool))
        if out.failed >= 0:
            self._check_finite(states)
        return StepBatch(times[1:], out.beam_u, out.beam_v, out.beam_a, recs)

    def _unilateral_batch(self, fast: FastSolver, vset: VehicleSet, con: ContactBatch,
                          beam_state: tuple[FloatArray, FloatArray, FloatArray],
                          vehicle_state: tuple[FloatArray, FloatArray, FloatArray],
                          released: NDArray[np.bool_]) -> tuple[FastBatch, NDArray[np.bool_]]:
        """The steps of ``con`` with unilateral contact (see the module docstring): linear
        kernel runs accepted up to the first tension, active-set steps one at a time while a
        wheel is released. Returns the batch and the released flags (n, W)."""
        opts = self.options
        n, n_w = con.x.shape
        nb, n_v = self.beam.n_free, int(vset.offsets[-1])
        out = FastBatch(np.empty((n, nb)), np.empty((n, nb)), np.empty((n, nb)), np.empty((n, n_v)),
                        np.empty((n, n_v)), np.empty((n, n_v)), np.empty((n, n_w)), -1)
        air = np.zeros((n, n_w), dtype=bool)
        bstate = tuple(np.array(a, dtype=np.float64) for a in beam_state)
        vstate = tuple(np.array(a, dtype=np.float64) for a in vehicle_state)
        rel = np.array(released, dtype=bool)
        failed = -1
        s = 0
        window = n  # linear look-ahead: short after a landing (lift-off often follows), then growing

        def keep(part: FastBatch, rows: slice, at: int, k: int) -> None:
            for name in ("beam_u", "beam_v", "beam_a", "q", "qd", "qdd", "force"):
                getattr(out, name)[at:at + k] = getattr(part, name)[rows]

        while s < n:
            if not rel.any():
                end = min(n, s + window)
                part = fast.advance(vset, _contact_slice(con, s, end), bstate, vstate,  # type: ignore[arg-type]
                                    opts.include_slope_term, opts.interaction)
                valid = end - s if part.failed < 0 else part.failed + 1
                window *= 4
                tension = np.flatnonzero((part.force[:valid] < 0.0).any(axis=1))
                k = valid if tension.size == 0 else int(tension[0])
                if k > 0:
                    keep(part, slice(0, k), s, k)
                    bstate = tuple(a[k - 1].copy() for a in (part.beam_u, part.beam_v, part.beam_a))
                    vstate = tuple(a[k - 1].copy() for a in (part.q, part.qd, part.qdd))
                    s += k
                if part.failed >= 0 and tension.size == 0:
                    failed = s - 1
                    break
                if tension.size == 0:
                    continue
            step, rel = self._unilateral_step(fast, vset, _contact_slice(con, s, s + 1), bstate, vstate, rel)
            keep(step, slice(0, 1), s, 1)
            air[s] = rel
            bstate = tuple(a[0].copy() for a in (step.beam_u, step.beam_v, step.beam_a))
            vstate = tuple(a[0].copy() for a in (step.q, step.qd, step.qdd))
            s += 1
            window = 16
            if step.failed >= 0:
                failed = s - 1
                break
        return replace(out, failed=failed), air

    def _unilateral_step(self, fast: FastSolver, vset: VehicleSet, con: ContactBatch,
                         bstate: tuple[FloatArray, ...], vstate: tuple[FloatArray, ...],
                         released: NDArray[np.bool_]) -> tuple[FastBatch, NDArray[np.bool_]]:
        """One step (``con`` has one row) with the active-set check; returns the step and
        the wheels released at its end."""
        rel = released.copy()
        trial = self._released_trial(fast, vset, con, bstate, vstate, rel)
        if rel.any():  # landing: a released wheel on or below the surface re-engages
            land = rel & (self._gaps(vset, con, trial) <= 0.0)
            if land.any():
                rel &= ~land
                trial = self._released_trial(fast, vset, con, bstate, vstate, rel)
        for _ in range(rel.size):  # lift-off: engaged wheels in tension are released
            if trial.failed >= 0:
                break
            tension = ~rel & (trial.force[0] < 0.0)
            if not tension.any():
                break
            rel |= tension
            trial = self._released_trial(fast, vset, con, bstate, vstate, rel)
        trial.force[0, rel] = 0.0
        return trial, rel

    def _released_trial(self, fast: FastSolver, vset: VehicleSet, con: ContactBatch,
                        bstate: tuple[FloatArray, ...], vstate: tuple[FloatArray, ...],
                        rel: NDArray[np.bool_]) -> FastBatch:
        """One kernel step with the wheels ``rel`` released: each gets a virtual rigid road
        (off the bridge, ḣ = 0) whose height makes its tyre force zero at the end of the step
        (the force is affine in the heights: |R| + 1 trial calls give them exactly)."""
        opts = self.options

        def run(c: ContactBatch) -> FastBatch:
            return fast.advance(vset, c, bstate, vstate, opts.include_slope_term, opts.interaction)  # type: ignore[arg-type]

        if not rel.any():
            return run(con)
        idx = np.flatnonzero(rel)
        on = con.on_beam.copy()
        on[0, idx] = False
        rate = con.h_rate.copy()
        rate[0, idx] = 0.0
        h = con.h.copy()
        base = _with_heights(con, h, rate, on)
        f0 = run(base).force[0, idx]
        if not np.all(np.isfinite(f0)):
            return run(base)
        scale = vset.static_loads[idx] / vset.tyre_stiffness[idx]  # static tyre deflection [m]
        jac = np.empty((idx.size, idx.size))
        for j, w in enumerate(idx):
            hj = h.copy()
            hj[0, w] += scale[j]
            jac[:, j] = (run(_with_heights(base, hj)).force[0, idx] - f0) / scale[j]
        h_star = h.copy()
        h_star[0, idx] += np.linalg.solve(jac, -f0)
        return run(_with_heights(base, h_star))

    def _gaps(self, vset: VehicleSet, con: ContactBatch, step: FastBatch) -> FloatArray:
        """Gap g [m] of every wheel above the road + bridge surface at the end of ``step``
        (:func:`~vbi_ros.core.contact.wheel_gap`; positive: in the air)."""
        rq = vset.rows @ step.q[0]
        z = con.h[0].copy()
        if self.options.interaction:
            u_ext = np.append(step.beam_u[0], 0.0)
            w = np.einsum("kj,kj->k", con.shape[0], u_ext[con.dofs[0]])
            z = z + np.where(con.on_beam[0], w, 0.0)
        return wheel_gap(rq, z, vset.static_loads, vset.tyre_stiffness)

    def _reference_step(self) -> None:
        """One step on the reference path (Python, assemble-and-solve)."""
        assert self._reference is not None
        if not self._started:
            self.start()
        t_prev = self.t
        t_new = float(self._step_times(1)[1])
        nm = self.newmark
        states = self.vehicles
        compat = self.options.vbi2d_compatible
        contacts = []
        for st in states:
            speed = float(st.motion.speed(t_prev)) if compat else None
            contacts.append(vehicle_contacts(self.beam, self.profile, st.model, st.motion,
                                             t_prev, t_new, coupling_speed=speed, strict_ends=compat))
        # Moving-load mode: the solver sees every wheel on the rigid road.
        coupled = contacts if self.options.interaction else [
            replace(c, on_beam=np.zeros_like(c.on_beam)) for c in contacts]
        v_terms = [nm.predictors(st.q, st.qd, st.qdd) for st in states]
        b_mass, b_damp = nm.predictors(self.beam_u, self.beam_v, self.beam_a)
        step = StepInput(
            vehicles=[st.model for st in states],
            contacts=coupled,
            vehicle_mass_terms=[vt[0] for vt in v_terms],
            vehicle_damping_terms=[vt[1] for vt in v_terms],
            beam_mass_terms=b_mass,
            beam_damping_terms=b_damp,
            include_slope_term=self.options.include_slope_term,
        )
        new_vehicle_u, new_beam_u = self._reference.solve(step)
        if not self.options.interaction:
            # Moving loads: the tyre forces on the rigid road at the end of the step, applied
            # to the beam at the true wheel positions.
            for st, q_new, con in zip(states, new_vehicle_u, contacts):
                qd_new, _ = nm.update(st.q, st.qd, st.qdd, q_new)
                st.contact_force = _rigid_road_forces(st.model, con, q_new, qd_new)
            loads = self._moving_loads(states, contacts)
            beam_only = replace(step, vehicles=[], contacts=[], vehicle_mass_terms=[],
                                vehicle_damping_terms=[], beam_load=loads)
            _, new_beam_u = self._reference.solve(beam_only)
        self.beam_v, self.beam_a = nm.update(self.beam_u, self.beam_v, self.beam_a, new_beam_u)
        self.beam_u = new_beam_u
        for st, q_new, con in zip(states, new_vehicle_u, contacts):
            st.qd, st.qdd = nm.update(st.q, st.qd, st.qdd, q_new)
            st.q = q_new
            st.contacts = con
        self.t = t_new
        self.step_index += 1
        self._check_finite(states)
        if self.options.interaction:
            for st in states:
                st.contact_force = self._forces(st)

    def snapshot(self) -> StepBatch:
        """The current state as a one-row :class:`StepBatch` (e.g. for t = 0)."""
        if not self._started:
            self.start()
        recs = {}
        for st in self._vehicles.values():
            rec = VehicleBatch.empty(1, st.model.n_dof, st.model.n_wheels)
            rec.store(0, st)
            recs[st.vehicle_id] = rec
        return StepBatch(np.array([self.t]), self.beam_u[None].copy(), self.beam_v[None].copy(),
                         self.beam_a[None].copy(), recs)

    # ------------------------------------------------------------------ outputs
    @property
    def beam_u_full(self) -> FloatArray:
        """Beam displacement over all DOFs (n_dof,), zeros at fixed DOFs."""
        return self.beam.expand(self.beam_u)

    @property
    def beam_v_full(self) -> FloatArray:
        return self.beam.expand(self.beam_v)

    @property
    def beam_a_full(self) -> FloatArray:
        return self.beam.expand(self.beam_a)

    # ------------------------------------------------------------------ internals
    def _step_times(self, n: int) -> FloatArray:
        """Times (n + 1,) of the next ``n`` steps, starting with the current time: t + k·dt
        accumulated, or the slice of the fixed grid."""
        if self._grid is None:
            return np.cumsum(np.concatenate([[self.t], np.full(n, self.options.dt)]))
        end = self.step_index + n
        if end >= self._grid.size:
            raise field_error(SolverError, "times", f"{self._grid.size - 1} steps",
                              f"the fixed time grid ends at t = {self._grid[-1]:.9g} s; "
                              f"cannot advance to step {end}")
        return self._grid[self.step_index:end + 1]

    def _contacts(self, st: VehicleState, t_prev: float, t: float) -> VehicleContacts:
        return vehicle_contacts(self.beam, self.profile, st.model, st.motion, t_prev, t,
                                strict_ends=self.options.vbi2d_compatible)

    def _ext(self, vec: FloatArray) -> FloatArray:
        return np.append(vec, 0.0)

    def _surface(self, con: VehicleContacts) -> FloatArray:
        w = np.einsum("kj,kj->k", con.shape, self._ext(self.beam_u)[con.dofs])
        return con.h + w  # type: ignore[no-any-return]

    def _forces(self, st: VehicleState) -> FloatArray:
        assert st.contacts is not None
        if not self.options.interaction:
            return _rigid_road_forces(st.model, st.contacts, st.q, st.qd)
        return contact_forces(st.model, st.contacts, st.q, st.qd, self._ext(self.beam_u),
                              self._ext(self.beam_v), self.options.include_slope_term)

    def _moving_loads(self, states: list[VehicleState],
                      contacts: list[VehicleContacts] | None = None) -> FloatArray:
        """Free-DOF beam load of the vehicles' current tyre forces (moving-load mode)."""
        load = np.zeros(self.beam.n_free + 1)
        for i, st in enumerate(states):
            con = contacts[i] if contacts is not None else st.contacts
            assert con is not None
            rows = self.beam.contact_rows(con.x, self.options.vbi2d_compatible)
            np.add.at(load, rows.dofs, -rows.shape * st.contact_force[:, None])
        return load[:-1]

    def _check_finite(self, states: Iterable[VehicleState]) -> None:
        if np.all(np.isfinite(self.beam_u)) and all(np.all(np.isfinite(s.q)) for s in states):
            return
        bad = [s.name for s in states if not np.all(np.isfinite(s.q))]
        raise SolverError(
            f"the state became non-finite at t = {self.t:.6g} s (step {self.step_index}); "
            f"vehicles affected: {bad or 'none (beam only)'}; reduce dt or check the model",
            step=self.step_index, t=self.t, vehicles=tuple(bad))

    def _static_equilibrium(self) -> None:
        """Solve the coupled static problem (no speed-dependent terms) at the current time,
        then set accelerations from the equations of motion with zero velocities."""
        states = self.vehicles
        dense = _dense_system(self.beam, states, include_rate_terms=False)
        u = _solve(dense.stiffness, dense.force)
        self._scatter(states, u, "q")
        full = _dense_system(self.beam, states, include_rate_terms=True,
                             include_slope=self.options.include_slope_term)
        acc = _solve(full.mass, full.force - full.stiffness @ u)
        self._scatter(states, acc, "qdd")

    def _scatter(self, states: list[VehicleState], vec: FloatArray, attr: str) -> None:
        off = 0
        for st in states:
            setattr(st, attr, vec[off:off + st.model.n_dof].copy())
            off += st.model.n_dof
        if attr == "q":
            self.beam_u = vec[off:].copy()
        else:
            self.beam_a = vec[off:].copy()


def _contact_slice(con: ContactBatch, lo: int, hi: int) -> ContactBatch:
    """Steps ``lo:hi`` of a contact batch (C-contiguous views)."""
    return ContactBatch(con.x[lo:hi], con.speed[lo:hi], con.signed_speed[lo:hi], con.h[lo:hi],
                        con.h_rate[lo:hi], con.dofs[lo:hi], con.shape[lo:hi], con.slope[lo:hi],
                        con.on_beam[lo:hi])


def _with_heights(con: ContactBatch, h: FloatArray, h_rate: FloatArray | None = None,
                  on_beam: NDArray[np.bool_] | None = None) -> ContactBatch:
    """``con`` with other profile heights (and rates, on-beam flags): a cheap ``replace``."""
    return ContactBatch(con.x, con.speed, con.signed_speed, h, con.h_rate if h_rate is None else h_rate,
                        con.dofs, con.shape, con.slope, con.on_beam if on_beam is None else on_beam)


def _rigid_road_forces(model: VehicleModel, con: VehicleContacts, q: FloatArray,
                       qd: FloatArray) -> FloatArray:
    """Tyre forces (positive pressing) of a vehicle on the rigid road profile."""
    rel = model.wheel_rows @ q - con.h
    rel_rate = model.wheel_rows @ qd - con.h_rate
    return np.asarray(model.static_wheel_loads - model.tyre_stiffness * rel - model.tyre_damping * rel_rate,
                      dtype=np.float64)


def _solve(a: FloatArray, b: FloatArray) -> FloatArray:
    """Dense a⁻¹b as float64."""
    return np.asarray(np.linalg.solve(a, b), dtype=np.float64)


@dataclass(frozen=True)
class _DenseSystem:
    mass: FloatArray
    stiffness: FloatArray
    force: FloatArray


def _dense_system(beam: BeamModel, states: list[VehicleState], include_rate_terms: bool,
                  include_slope: bool = True) -> _DenseSystem:
    """Dense coupled M, K (damping-free: only used with zero velocities) and F at the
    contacts stored in ``states``. Without rate terms: no c_t·ḣ and no c_t·v·N' terms."""
    nb = beam.n_free
    n_v = sum(st.model.n_dof for st in states)
    n = n_v + nb
    mass = np.zeros((n, n))
    stiff = np.zeros((n, n))
    force = np.zeros(n)
    mass[n_v:, n_v:] = beam.mass
    stiff[n_v:, n_v:] = beam.stiffness
    off = 0
    for st in states:
        m, con = st.model, st.contacts
        assert con is not None
        sl = slice(off, off + m.n_dof)
        mass[sl, sl] = m.mass
        stiff[sl, sl] = m.stiffness
        rate = con.h_rate if include_rate_terms else np.zeros_like(con.h)
        load = m.tyre_stiffness * con.h + m.tyre_damping * rate
        force[sl] += m.wheel_rows.T @ load
        for w in np.flatnonzero(con.on_beam):
            nvec = np.zeros(nb + 1)
            np.add.at(nvec, con.dofs[w], con.shape[w])
            svec = np.zeros(nb + 1)
            np.add.at(svec, con.dofs[w], con.slope[w])
            nv, sv = nvec[:nb], svec[:nb]
            kt, ct = m.tyre_stiffness[w], m.tyre_damping[w]
            r = m.wheel_rows[w]
            cv = ct * con.signed_speed if (include_rate_terms and include_slope) else 0.0
            stiff[n_v:, n_v:] += kt * np.outer(nv, nv) + cv * np.outer(nv, sv)
            stiff[n_v:, sl] += -kt * np.outer(nv, r)
            stiff[sl, n_v:] += -kt * np.outer(r, nv) - cv * np.outer(r, sv)
            force[n_v:] -= nv * (m.static_wheel_loads[w] + load[w])
        off += m.n_dof
    return _DenseSystem(mass, stiff, force)
