"""The vehicle–bridge event split into its two subsystems, assembled for the iterative
procedures, with the contact data of every time sample.

* Vehicles: all of them stacked into one block-diagonal system M_v, C_v, K_v (n_v DOFs,
  ``dof_offsets`` per vehicle) with the stacked wheel rows R (W × n_v, ``wheel_offsets``), tyre
  stiffness k_t [N/m], damping c_t [N·s/m] and static wheel loads P [N] (positive pressing).
  They ride on a surface z_k = h + N_k·w under each wheel k, with
  ż_k = ḣ + N_k·ẇ + v·N'_k·w (the last, speed-times-slope term only with
  ``include_slope_term``); their road input is Rᵀ(k_t∘z + c_t∘ż).
* Tyre forces, positive pressing on the road: f_k = P_k − k_t(r_k·q − z_k) − c_t(r_k·q̇ − ż_k).
* Beam: the free DOFs (Rayleigh damping) under the moving loads −N_kᵀ f_k, distributed to the
  nodes with the Hermite shape functions (consistent loads).

The contact data (wheel positions x [m], profile h [m] and its secant rate ḣ [m/s], signed
coupling speed [m/s], Hermite rows) are those of the coupled solver, from
:mod:`vbi_ros.core.contact`: sample 0 as its start (:func:`~vbi_ros.core.contact.vehicle_contacts`,
rate over a short look-ahead, coupling speed at t0), samples k >= 1 as its steps t_{k−1} -> t_k
(:func:`~vbi_ros.core.contact.batch_contacts`). Only the assembly is here: the equations of
motion of the subsystems are integrated by :mod:`vbi_ros.core.iterative.integrator`,
independently of the coupled stepper, on purpose (an independent check of it).

Displacements [m] positive up, rotations [rad]; arrays over the grid are (n_t, …).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vbi_ros.core.beam import BeamModel
from vbi_ros.core.contact import ContactBatch, batch_contacts, vehicle_contacts
from vbi_ros.core.iterative.integrator import SubsystemNewmark
from vbi_ros.core.newmark import NewmarkConstants
from vbi_ros.core.profile import RoadProfile
from vbi_ros.core.simulate import (
    SimulationConfig,
    _static_response,
    check_profile_coverage,
    check_time_step,
    simulation_profile,
    time_grid,
)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


def sample_contacts(config: SimulationConfig, profile: RoadProfile, t: FloatArray) -> ContactBatch:
    """Contact data of all wheels (vehicles in order, W) at every sample of ``t`` (n_t,):
    row 0 as the coupled stepper's start, rows k >= 1 as its step t_{k−1} -> t_k (coupling
    speed at t_k, or at t_{k−1} in VBI-2D mode). In VBI-2D mode ḣ at t0 is 0 (B25)."""
    compat = config.options.vbi2d_compatible
    beam = config.beam
    pairs = [(v.model, v.motion) for v in config.vehicles]
    steps = batch_contacts(beam, profile, pairs, t, coupling_at_start=compat, strict_ends=compat)
    t0 = float(t[0])
    first = [vehicle_contacts(beam, profile, m, mo, t0, t0, strict_ends=compat) for m, mo in pairs]

    def row0(values: list[FloatArray]) -> FloatArray:
        return np.concatenate(values or [np.zeros(0)])[None]

    rate0 = row0([c.h_rate for c in first])
    if compat:
        rate0[:] = 0.0
    speed0 = row0([np.full(c.x.size, c.speed) for c in first])
    signed0 = row0([np.full(c.x.size, c.signed_speed) for c in first])
    dofs0 = np.concatenate([c.dofs for c in first] or [np.zeros((0, 4), dtype=np.intp)])[None]
    cube0 = [np.concatenate([getattr(c, name) for c in first] or [np.zeros((0, 4))])[None]
             for name in ("shape", "slope")]
    return ContactBatch(
        x=np.concatenate([row0([c.x for c in first]), steps.x]),
        speed=np.concatenate([speed0, steps.speed]),
        signed_speed=np.concatenate([signed0, steps.signed_speed]),
        h=np.concatenate([row0([c.h for c in first]), steps.h]),
        h_rate=np.concatenate([rate0, steps.h_rate]),
        dofs=np.concatenate([dofs0.astype(np.int64), steps.dofs]),
        shape=np.concatenate([cube0[0], steps.shape]),
        slope=np.concatenate([cube0[1], steps.slope]),
        on_beam=np.concatenate([np.concatenate([c.on_beam for c in first] or [np.zeros(0, dtype=np.bool_)])[None],
                                steps.on_beam]),
    )


@dataclass
class Problem:
    """The event split into vehicles and beam, with the contact data of every sample."""

    config: SimulationConfig
    t: FloatArray
    dt: float
    nm: NewmarkConstants
    # Vehicles (all stacked): offsets into the DOF and wheel vectors.
    dof_offsets: IntArray
    wheel_offsets: IntArray
    mass_v: FloatArray
    stiff_v: FloatArray
    rows: FloatArray  # R (W, n_v)
    kt: FloatArray
    ct: FloatArray
    p_static: FloatArray
    # Contacts at every sample (n_t, W) and rows (n_t, W, 4).
    x: FloatArray
    h: FloatArray
    h_rate: FloatArray
    vs: FloatArray  # signed coupling speed [m/s]
    dofs: IntArray
    shape: FloatArray
    slope: FloatArray
    on_beam: NDArray[np.bool_]
    flat: IntArray  # (n_t, W, 4) indices into the flattened (n_t, n_free + 1) arrays
    veh: SubsystemNewmark
    beam_nm: SubsystemNewmark
    bm_matrix: FloatArray  # (n_free, n_nodes): BM = u_free @ bm_matrix
    disp_static: FloatArray  # (n_t, n_dof)
    bm_static: FloatArray  # (n_t, n_nodes)

    @property
    def beam(self) -> BeamModel:
        return self.config.beam

    @property
    def n_t(self) -> int:
        return int(self.t.size)

    @property
    def nb(self) -> int:
        return self.beam.n_free

    @property
    def nv(self) -> int:
        return int(self.dof_offsets[-1])

    @classmethod
    def build(cls, config: SimulationConfig) -> Problem:
        """Check the run (time step, profile coverage) and assemble it."""
        t, dt = time_grid(config)
        check_time_step(config, dt)
        check_profile_coverage(config, float(t[-1]))
        opts = config.options
        nm = NewmarkConstants(dt, opts.gamma, opts.beta)
        beam = config.beam
        models = [v.model for v in config.vehicles]
        dof_off = np.concatenate([[0], np.cumsum([m.n_dof for m in models], dtype=np.intp)]).astype(np.intp)
        wh_off = np.concatenate([[0], np.cumsum([m.n_wheels for m in models], dtype=np.intp)]).astype(np.intp)
        n_v, n_w = int(dof_off[-1]), int(wh_off[-1])
        mats = [np.zeros((n_v, n_v)) for _ in range(3)]
        rows = np.zeros((n_w, n_v))
        for i, m in enumerate(models):
            dof = slice(dof_off[i], dof_off[i + 1])
            rows[wh_off[i]:wh_off[i + 1], dof] = m.wheel_rows
            for mat, part in zip(mats, (m.mass, m.damping, m.stiffness)):
                mat[dof, dof] = part
        mass_v, damp_v, stiff_v = mats

        def cat(name: str) -> FloatArray:
            return np.concatenate([np.asarray(getattr(m, name), dtype=np.float64) for m in models] or [np.zeros(0)])

        n_t = t.size
        compat = opts.vbi2d_compatible
        con = sample_contacts(config, simulation_profile(config), t)
        nb = beam.n_free
        dofs = con.dofs.astype(np.intp)
        flat = (np.arange(n_t, dtype=np.intp)[:, None, None] * (nb + 1) + dofs).astype(np.intp)
        bm_matrix = beam.bending_moment(beam.expand(np.eye(nb)))
        disp_static, bm_static = _static_response(
            beam, config.vehicles,
            [{"wheel_x": con.x[:, wh_off[i]:wh_off[i + 1]]} for i in range(len(models))], n_t,
            strict_ends=compat)
        return cls(
            config=config, t=t, dt=dt, nm=nm, dof_offsets=dof_off, wheel_offsets=wh_off,
            mass_v=mass_v, stiff_v=stiff_v, rows=rows,
            kt=cat("tyre_stiffness"), ct=cat("tyre_damping"), p_static=cat("static_wheel_loads"),
            x=con.x, h=con.h, h_rate=con.h_rate, vs=np.ascontiguousarray(con.signed_speed), dofs=dofs,
            shape=con.shape, slope=con.slope, on_beam=con.on_beam, flat=flat,
            veh=SubsystemNewmark(mass_v, damp_v, stiff_v, nm),
            beam_nm=SubsystemNewmark(beam.mass, beam.damping, beam.stiffness, nm),
            bm_matrix=bm_matrix, disp_static=disp_static, bm_static=bm_static,
        )

    # ------------------------------------------------------------------ building blocks
    def extend(self, u: FloatArray) -> FloatArray:
        """(..., n_free) -> (..., n_free + 1) with a zero in the last slot (fixed DOFs)."""
        out = np.zeros((*u.shape[:-1], self.nb + 1))
        out[..., :-1] = u
        return out

    def under_wheels(self, u: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Beam part of the surface [m] and its rate [m/s] under every wheel, whole grid (n_t, W)."""
        ue = self.extend(u).reshape(-1)[self.flat]
        ve = self.extend(v).reshape(-1)[self.flat]
        w = np.einsum("twj,twj->tw", self.shape, ue)
        wd = np.einsum("twj,twj->tw", self.shape, ve)
        if self.config.options.include_slope_term:
            wd = wd + self.vs * np.einsum("twj,twj->tw", self.slope, ue)
        return w, wd

    def under_wheels_at(self, k: int, u: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """As :meth:`under_wheels` at sample ``k`` for free-DOF vectors (n_free,)."""
        ue = np.append(u, 0.0)[self.dofs[k]]
        w = np.einsum("wj,wj->w", self.shape[k], ue)
        wd = np.einsum("wj,wj->w", self.shape[k], np.append(v, 0.0)[self.dofs[k]])
        if self.config.options.include_slope_term:
            wd = wd + self.vs[k] * np.einsum("wj,wj->w", self.slope[k], ue)
        return w, wd

    def road_input(self, z: FloatArray, zd: FloatArray) -> FloatArray:
        """Vehicle load Rᵀ(k_t z + c_t ż) [N], (..., W) -> (..., n_v)."""
        return np.asarray((self.kt * z + self.ct * zd) @ self.rows, dtype=np.float64)

    def forces(self, q: FloatArray, qd: FloatArray, z: FloatArray, zd: FloatArray) -> FloatArray:
        """Tyre forces [N], positive pressing, (..., W)."""
        return np.asarray(self.p_static - self.kt * (q @ self.rows.T - z) - self.ct * (qd @ self.rows.T - zd),
                          dtype=np.float64)

    def static_forces(self, q: FloatArray, z: FloatArray) -> FloatArray:
        """Tyre forces [N] without the damper (the static equilibrium), (W,)."""
        return np.asarray(self.p_static - self.kt * (self.rows @ q - z), dtype=np.float64)

    def beam_loads(self, force: FloatArray) -> FloatArray:
        """Free-DOF beam loads −Σ N_k f_k [N, N·m] for tyre forces (n_t, W) -> (n_t, n_free)."""
        width = self.nb + 1
        vals = -self.shape * force[..., None]
        out = np.bincount(self.flat.reshape(-1), weights=vals.reshape(-1), minlength=self.n_t * width)
        return np.asarray(out.reshape(self.n_t, width)[:, :-1], dtype=np.float64)

    def beam_load_at(self, k: int, force: FloatArray) -> FloatArray:
        """As :meth:`beam_loads` at sample ``k``: tyre forces (W,) -> (n_free,)."""
        out = np.bincount(self.dofs[k].reshape(-1), weights=(-self.shape[k] * force[:, None]).reshape(-1),
                          minlength=self.nb + 1)
        return np.asarray(out[:-1], dtype=np.float64)

    def static_vehicles(self, z: FloatArray) -> FloatArray:
        """Vehicle DOFs (n_v,) in static equilibrium on the surface z (W,)."""
        if self.nv == 0:
            return np.zeros(0)
        return np.asarray(np.linalg.solve(self.stiff_v, self.road_input(z, np.zeros_like(z))), dtype=np.float64)

    def vehicle_acceleration(self, q: FloatArray, z: FloatArray, zd: FloatArray) -> FloatArray:
        """M_v⁻¹(Rᵀ(k_t z + c_t ż) − K_v q) with zero velocities."""
        if self.nv == 0:
            return np.zeros(0)
        return np.asarray(np.linalg.solve(self.mass_v, self.road_input(z, zd) - self.stiff_v @ q), dtype=np.float64)

    def beam_initial(self, static_load: FloatArray, load: FloatArray) -> FloatArray:
        """Beam state (u, 0, ü) at t0: static under ``static_load``, acceleration from the
        equations of motion under ``load``."""
        beam = self.beam
        u0 = beam.static_solve(static_load)
        a0 = np.linalg.solve(beam.mass, load - beam.stiffness @ u0)
        return np.concatenate([u0, np.zeros(self.nb), a0])

    def vehicle_x0_prescribed(self) -> FloatArray:
        """VBI-2D / moving-load start: equilibrium on the rigid road, at rest, ü = 0."""
        q0 = self.static_vehicles(self.h[0])
        return np.concatenate([q0, np.zeros(2 * self.nv)])


__all__ = ["Problem", "sample_contacts"]
