"""Wheel–surface contact data for one instant, or for a batch of steps, of the event's wheels.

For each wheel k this gathers the quantities the coupled equations need: its position, the
vehicle speed, the road profile h and ḣ under it, the beam interpolation rows (Hermite N and
dN/dx in free-DOF numbering, zero when off the beam), the tyre stiffness k_t and damping c_t,
and the static wheel load P (positive pressing on the road).

The tyre force on the road, positive pressing, is
f_k = P_k − k_t·(r_k·q − z_k) − c_t·(r_k·q̇ − ż_k), with z = h + N·w the surface under
the wheel and ż = ḣ + N·ẇ + v·N'·w (the last, speed-times-slope term can be switched off).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from vbi_ros.core.beam import BeamModel
from vbi_ros.core.motion import Motion
from vbi_ros.core.profile import RoadProfile, profile_rate
from vbi_ros.core.vehicle import VehicleModel

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


class ContactModel(Enum):
    """The tyre–road contact law (scenario ``solver.contact``).

    ``LINEAR`` (default, VBI-2D): the tyre is a linear spring–damper that stays attached to
    the surface, so its force can go negative (tension); lift-off is only reported.
    ``UNILATERAL``: a wheel whose force would be negative is released (0 N, it leaves the
    surface) and re-engages when it comes back down onto the surface
    (:class:`~vbi_ros.core.stepper.CoupledStepper`, fast solver only).
    """

    LINEAR = "linear"
    UNILATERAL = "unilateral"


def wheel_gap(model_rows_q: FloatArray, surface: FloatArray, static_loads: FloatArray,
              tyre_stiffness: FloatArray) -> FloatArray:
    """Height [m] of each wheel's undeformed tyre above the surface: g = r·q − z − P/k_t
    (positive up: the wheel is in the air when g > 0; the linear tyre's spring force is
    −k_t·g). ``model_rows_q`` = r·q [m] (DOFs from static equilibrium), ``surface`` z [m]."""
    return np.asarray(model_rows_q - surface - static_loads / tyre_stiffness, dtype=np.float64)


@dataclass(frozen=True)
class VehicleContacts:
    """Contact data of one vehicle's wheels (n_w,) at one instant."""

    x: FloatArray
    speed: float  # speed magnitude used in the coupling terms [m/s]
    direction: int  # +1 / −1
    h: FloatArray
    h_rate: FloatArray
    dofs: IntArray  # (n_w, 4)
    shape: FloatArray  # (n_w, 4)
    slope: FloatArray  # (n_w, 4), dN/dx along +x
    on_beam: NDArray[np.bool_]

    @property
    def signed_speed(self) -> float:
        """dx/dt of the wheels [m/s]."""
        return self.speed * self.direction


def wheel_positions(model: VehicleModel, motion: Motion, t: float) -> FloatArray:
    """Positions x [m] of the wheels (n_w,) at time t."""
    front = float(motion.position(t))
    return np.asarray(front - int(motion.direction) * model.axle_spacing, dtype=np.float64)


def vehicle_contacts(beam: BeamModel, profile: RoadProfile, model: VehicleModel, motion: Motion,
                     t_prev: float, t: float, coupling_speed: float | None = None,
                     strict_ends: bool = False) -> VehicleContacts:
    """Contact data at time ``t``; ḣ is the secant over the step from ``t_prev``.

    ``coupling_speed`` overrides the speed used in the v·N' coupling terms (VBI-2D uses the
    speed at the start of the step). ``strict_ends``: VBI-2D's exact on-beam test
    (:meth:`~vbi_ros.core.beam.BeamModel.locate`).
    """
    x = wheel_positions(model, motion, t)
    speed = float(motion.speed(t))
    if t_prev < t:
        rate = profile_rate(profile, wheel_positions(model, motion, t_prev), x, speed)
    else:
        ahead = wheel_positions(model, motion, t + 1e-3)
        rate = profile_rate(profile, x, ahead, speed)
    rows = beam.contact_rows(x, strict_ends)
    return VehicleContacts(
        x=x,
        speed=speed if coupling_speed is None else coupling_speed,
        direction=int(motion.direction),
        h=profile.height(x),
        h_rate=rate,
        dofs=rows.dofs,
        shape=rows.shape,
        slope=rows.slope,
        on_beam=rows.on_beam,
    )


def surface_under_wheels(contacts: VehicleContacts, beam_u_ext: FloatArray, beam_v_ext: FloatArray,
                         include_slope_term: bool) -> tuple[FloatArray, FloatArray]:
    """Surface elevation z and its rate ż under each wheel; beam vectors extended by one zero."""
    w = np.einsum("kj,kj->k", contacts.shape, beam_u_ext[contacts.dofs])
    wd = np.einsum("kj,kj->k", contacts.shape, beam_v_ext[contacts.dofs])
    z = contacts.h + w
    zd = contacts.h_rate + wd
    if include_slope_term:
        zd = zd + contacts.signed_speed * np.einsum("kj,kj->k", contacts.slope, beam_u_ext[contacts.dofs])
    return z, zd


def contact_forces(model: VehicleModel, contacts: VehicleContacts, q: FloatArray, qd: FloatArray,
                   beam_u_ext: FloatArray, beam_v_ext: FloatArray,
                   include_slope_term: bool) -> FloatArray:
    """Tyre forces on the road (n_w,) [N], positive pressing."""
    z, zd = surface_under_wheels(contacts, beam_u_ext, beam_v_ext, include_slope_term)
    rel = model.wheel_rows @ q - z
    rel_rate = model.wheel_rows @ qd - zd
    return np.asarray(model.static_wheel_loads - model.tyre_stiffness * rel
                      - model.tyre_damping * rel_rate, dtype=np.float64)


@dataclass(frozen=True)
class ContactBatch:
    """Contact data of all wheels of the event (vehicles in order, W wheels) at the end of
    each of n steps: arrays (n, W), rows (n, W, 4). ``speed`` is the coupling speed
    magnitude, ``signed_speed`` its dx/dt; ``dofs`` are int64 for the kernel."""

    x: FloatArray
    speed: FloatArray
    signed_speed: FloatArray
    h: FloatArray
    h_rate: FloatArray
    dofs: NDArray[np.int64]
    shape: FloatArray
    slope: FloatArray
    on_beam: NDArray[np.bool_]

    def vehicle(self, k: int, lo: int, hi: int, direction: int) -> VehicleContacts:
        """Step ``k`` of the wheels ``lo:hi`` (one vehicle) as :class:`VehicleContacts`."""
        return VehicleContacts(
            x=self.x[k, lo:hi].copy(), speed=float(self.speed[k, lo]), direction=direction,
            h=self.h[k, lo:hi].copy(), h_rate=self.h_rate[k, lo:hi].copy(),
            dofs=self.dofs[k, lo:hi].astype(np.intp), shape=self.shape[k, lo:hi].copy(),
            slope=self.slope[k, lo:hi].copy(), on_beam=self.on_beam[k, lo:hi].copy())


def batch_contacts(beam: BeamModel, profile: RoadProfile,
                   vehicles: Sequence[tuple[VehicleModel, Motion]], times: FloatArray,
                   coupling_at_start: bool, strict_ends: bool = False) -> ContactBatch:
    """Contact data for the steps times[k] -> times[k + 1], k < n = times.size − 1.

    The same quantities as :func:`vehicle_contacts` at ``t = times[k + 1]`` with
    ``t_prev = times[k]`` (ḣ by the secant rule of :func:`profile_rate` over the step),
    for all steps and wheels at once. ``coupling_at_start``: the coupling speed is the speed
    at the start of each step (VBI-2D), else at its end. ``strict_ends``: VBI-2D's exact
    on-beam test (:meth:`~vbi_ros.core.beam.BeamModel.locate`).
    """
    n = times.size - 1
    xs, v_end, v_coup, sign = [], [], [], []
    for model, motion in vehicles:
        d = int(motion.direction)
        w = (n, model.n_wheels)
        xs.append(motion.position(times)[:, None] - d * model.axle_spacing[None, :])
        v_end.append(np.broadcast_to(motion.speed(times[1:])[:, None], w))
        v_coup.append(np.broadcast_to(motion.speed(times[:-1] if coupling_at_start else times[1:])[:, None], w))
        sign.append(np.full(model.n_wheels, float(d)))
    width = sum(m.n_wheels for m, _ in vehicles)
    if width == 0:
        flat, cube = np.zeros((n, 0)), np.zeros((n, 0, 4))
        return ContactBatch(flat, flat, flat, flat, flat, np.zeros((n, 0, 4), dtype=np.int64),
                            cube, cube, np.zeros((n, 0), dtype=np.bool_))
    x_all = np.concatenate(xs, axis=1)
    x_new = np.ascontiguousarray(x_all[1:])
    # Heights once per position, wheel by wheel (monotone x: fast interpolation).
    h_all = np.asarray(profile.height(np.ascontiguousarray(x_all.T)), dtype=np.float64).T
    h_new = np.ascontiguousarray(h_all[1:])
    rate = profile_rate(profile, x_all[:-1], x_new, np.concatenate(v_end, axis=1),
                        h_prev=h_all[:-1], h_now=h_new)
    speed = np.concatenate(v_coup, axis=1)
    rows = beam.contact_rows(x_new.reshape(-1), strict_ends)
    return ContactBatch(
        x=x_new, speed=speed, signed_speed=speed * np.concatenate(sign)[None, :],
        h=h_new, h_rate=rate,
        dofs=np.asarray(rows.dofs.reshape(n, width, 4), dtype=np.int64),
        shape=rows.shape.reshape(n, width, 4), slope=rows.slope.reshape(n, width, 4),
        on_beam=rows.on_beam.reshape(n, width))
