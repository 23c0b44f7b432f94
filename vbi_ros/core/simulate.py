"""Whole-run simulation: a loop over :class:`~vbi_ros.core.stepper.CoupledStepper` that
records every step and post-processes bending moment, shear and the static responses.

Time t = 0 is the instant at which every vehicle is at its start position. Unless a duration
is given, the run lasts until the rear wheel of the last vehicle leaves the bridge, plus an
optional free-vibration tail.

With ``StepperOptions.vbi2d_compatible`` the run is laid out on VBI-2D's grid instead
(FEATURES §2.3, §2.4, §5 B42): the duration is VBI-2D's t_end (:func:`vbi2d_end_time`,
including the constant-speed tail of accelerating vehicles), the grid is
linspace(0, t_end, ceil(sps·t_end) + 1) (:func:`vbi2d_linspace`), step, ramp and sine profiles
are sampled on VBI-2D's 0.01 m profile grid (:func:`~vbi_ros.core.profile.vbi2d_profile`), and
the on-bridge test is VBI-2D's exact 0 <= x <= Lb.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from vbi_ros.core import kernel
from vbi_ros.core.beam import BeamModel
from vbi_ros.core.contact import wheel_positions
from vbi_ros.core.liftoff import LiftoffReport, detect_liftoff
from vbi_ros.core.motion import Direction, Motion
from vbi_ros.core.profile import RoadProfile, check_coverage, vbi2d_profile
from vbi_ros.core.step_solvers import banded_factor
from vbi_ros.core.stepper import CoupledStepper, StepperOptions
from vbi_ros.core.threads import single_blas_thread
from vbi_ros.core.vehicle import VehicleModel
from vbi_ros.errors import ScenarioError, field_error

FloatArray = NDArray[np.float64]
log = logging.getLogger(__name__)

MIN_STEPS_PER_PERIOD_WARNING = 10
"""Fewer Newmark steps per period than this gives a period error above ~3 %: warn."""

VBI2D_TAIL = 0.01
"""Constant-speed tail [m] VBI-2D appends beyond the needed profile end to the speed points
of options 2 and 3 (FEATURES §2.3)."""


@dataclass(frozen=True)
class VehicleEntry:
    """A vehicle of the event: its model, motion and labels."""

    model: VehicleModel
    motion: Motion
    name: str
    preset: str = "custom"


@dataclass(frozen=True)
class SimulationConfig:
    """An event: bridge, road, vehicles and integration options."""

    beam: BeamModel
    profile: RoadProfile
    vehicles: tuple[VehicleEntry, ...]
    options: StepperOptions
    duration: float | None = None
    free_vibration: float = 0.0
    steps_per_second: float | None = None
    """VBI-2D's steps per second (B42) for the compatible grid; None: 1/options.dt."""


@dataclass(frozen=True)
class VehicleResult:
    """Time histories of one vehicle; arrays are (n_t, ...) as documented in docs/npz_format.md."""

    name: str
    preset: str
    dof_names: tuple[str, ...]
    u: FloatArray
    v: FloatArray
    a: FloatArray
    frequencies_hz: FloatArray
    static_wheel_loads: FloatArray
    axle_spacing: FloatArray
    wheel_bodies: tuple[int, ...]
    x: FloatArray
    speed: FloatArray
    direction: int
    wheel_x: FloatArray
    wheel_profile: FloatArray
    wheel_on_beam: NDArray[np.bool_]
    contact_force: FloatArray
    wheel_airborne: NDArray[np.bool_] | None = None
    """(n_t, n_wheels): released by the unilateral contact (0 N, in the air); ``None`` or all
    False with the linear contact."""


@dataclass(frozen=True)
class SimulationResult:
    """Outputs of a run: beam arrays (n_t, n_nodes) and one :class:`VehicleResult` each."""

    t: FloatArray
    dt: float
    beam_length: float
    beam_x: FloatArray
    beam_supports_x: FloatArray
    beam_frequencies_hz: FloatArray
    beam_mode_shapes: FloatArray
    beam_disp: FloatArray
    beam_rot: FloatArray
    beam_vel: FloatArray
    beam_acc: FloatArray
    beam_bm: FloatArray
    beam_shear: FloatArray
    beam_disp_static: FloatArray
    beam_bm_static: FloatArray
    vehicles: tuple[VehicleResult, ...]

    def liftoff(self) -> tuple[LiftoffReport, ...]:
        """Wheel lift-off of each vehicle (:func:`~vbi_ros.core.liftoff.detect_liftoff`: per
        wheel the first time [s], the total duration [s] and the intervals in which the
        contact force is negative or the wheel is airborne)."""
        return tuple(detect_liftoff(self.t, v.contact_force, v.wheel_airborne) for v in self.vehicles)


def exit_time(entry: VehicleEntry, beam_length: float) -> float:
    """Time [s] at which the rear wheel of ``entry`` leaves the bridge (0 if already off)."""
    m = entry.motion
    d = int(m.direction)
    x_exit = beam_length + entry.model.wheelbase if d > 0 else -entry.model.wheelbase
    s = (x_exit - m.start_x) * d
    return m.time_at_distance(s) if s > 0 else m.t_start


def vbi2d_end_time(entry: VehicleEntry, beam_length: float) -> float:
    """VBI-2D's simulated time t_end_i [s] of one vehicle, in VBI-2D's arithmetic.

    FEATURES §2.4 (B43), with x0 the first speed point (option 1: the start):
    prof_x0 = −wheelbase + x0·[x0 < 0] and prof_x_end = Lb + wheelbase + (x0 − Lb)·[x0 > 0].

    * Constant speed (option 1): t_end_i = (prof_x_end − prof_x0 − wheelbase)/|v|.
    * Variable speed (options 2 and 3, §2.3): "both append a constant-speed tail up to 0.01 m
      beyond the needed profile end", the needed range being [min(0, prof_x0),
      max(Lb, prof_x_end)]: the point max(Lb, prof_x_end) + 0.01 (left to right) or
      min(0, prof_x0) − 0.01 (right to left) is appended with the last speed, duplicates
      removed (given points never repeat here); "the times follow from Δx / mean(v)" and
      t_end_i "is the last entry of t_values". If the given points already reach beyond that
      point, nothing is appended (§2.3 does not say; the run then ends at the last point).

    ``Motion.t_start`` (0 for scenario vehicles; VBI-2D has none) is added.
    """
    m = entry.motion
    wb = entry.model.wheelbase
    x0 = m.given_x[0] if m.given_x is not None else m.start_x
    prof_x0 = -wb + x0 * float(x0 < 0)
    prof_x_end = beam_length + wb + (x0 - beam_length) * float(x0 > 0)
    if m.given_x is None:
        return m.t_start + (prof_x_end - prof_x0 - wb) / m.speeds[0]
    d = int(m.direction)
    xs = list(m.given_x)
    vs = [d * v for v in m.speeds]  # VBI-2D's signed vel_values
    tail = max(beam_length, prof_x_end) + VBI2D_TAIL if d > 0 else min(0.0, prof_x0) - VBI2D_TAIL
    if (tail - xs[-1]) * d > 0:
        xs.append(tail)
        vs.append(vs[-1])
    t_end = 0.0
    for i in range(len(xs) - 1):  # t_values = cumsum(Δx ./ mean(v)), in order
        t_end += (xs[i + 1] - xs[i]) / ((vs[i] + vs[i + 1]) / 2)
    return m.t_start + t_end


def event_duration(config: SimulationConfig) -> float:
    """Simulated time [s]: the given duration, or the last exit plus the free vibration.

    In VBI-2D-compatible mode the "last exit" is VBI-2D's max_i t_end_i
    (:func:`vbi2d_end_time`; FEATURES §2.4: t_end = max_i(t_end_i) + free_vib_seconds)."""
    if config.duration is not None:
        return config.duration
    if config.options.vbi2d_compatible:
        ends = (vbi2d_end_time(v, config.beam.length) for v in config.vehicles)
    else:
        ends = (exit_time(v, config.beam.length) for v in config.vehicles)
    return max(ends, default=0.0) + config.free_vibration


def check_time_step(config: SimulationConfig, dt: float) -> None:
    """Reject a dt beyond the Nyquist limit of any vehicle mode or the first beam mode, and
    warn when it gives fewer than 10 steps per period."""
    freqs = [(float(v.model.frequencies_hz.max()), f"vehicle '{v.name}'") for v in config.vehicles]
    freqs.append((float(config.beam.frequencies_hz[0]), "the bridge's first mode"))
    for f, who in freqs:
        if dt > 1.0 / (2.0 * f):
            raise field_error(ScenarioError, "solver.dt", dt,
                              f"cannot resolve {who} at {f:.3g} Hz; use dt <= {1 / (2 * f):.3g} s "
                              f"(<= {1 / (MIN_STEPS_PER_PERIOD_WARNING * f):.3g} s recommended)")
        if dt > 1.0 / (MIN_STEPS_PER_PERIOD_WARNING * f):
            log.warning("solver.dt = %g s gives fewer than %d steps per period of %s (%.3g Hz)",
                        dt, MIN_STEPS_PER_PERIOD_WARNING, who, f)


def vbi2d_linspace(t_end: float, n_steps: int) -> FloatArray:
    """linspace(0, t_end, n_steps + 1) as Octave computes it: both ends set exactly,
    delta = t_end/n_steps, t_k = k·delta in the first half and t_end − (n_steps − k)·delta in
    the second, the middle sample of an odd count t_end/2. (Matlab's linspace computes
    k·t_end/n_steps, which differs by at most an ulp of t.)"""
    n_pts = n_steps + 1
    t = np.empty(n_pts, dtype=np.float64)
    delta = t_end / n_steps
    half = n_pts // 2
    i = np.arange(1, half, dtype=np.float64)
    t[1:half] = i * delta
    t[n_pts - 1 - np.arange(1, half)] = t_end - i * delta
    if n_pts % 2 == 1:
        t[half] = t_end / 2
    t[0] = 0.0
    t[-1] = t_end
    return t


def time_grid(config: SimulationConfig) -> tuple[FloatArray, float]:
    """Sample times (n_t,) and the step actually used.

    By default t_k = k·dt with enough steps to cover the duration (a step is added only if
    the duration exceeds a whole number of steps by more than 1e-9 of a step, so round-off in
    the duration does not add one).

    In VBI-2D-compatible mode the grid is VBI-2D's (FEATURES §5, B42): "t = linspace(0, t_end,
    ceil(sps·t_end) + 1), so dt = t_end/ceil(sps·t_end)", with sps the steps per second
    (``config.steps_per_second``, else 1/dt) and t_end from :func:`event_duration`; no
    tolerance, so a t_end a round-off above a whole number of steps gets one more step, as
    in VBI-2D.
    """
    duration = event_duration(config)
    if not (math.isfinite(duration) and duration > 0):
        raise field_error(ScenarioError, "solver.duration", duration,
                          "the event has zero length; give a duration or move the vehicles")
    dt = config.options.dt
    if config.options.vbi2d_compatible:
        sps = config.steps_per_second if config.steps_per_second is not None else 1.0 / dt
        n_steps = max(1, math.ceil(sps * duration))
        return vbi2d_linspace(duration, n_steps), duration / n_steps
    n_steps = max(1, math.ceil(duration / dt - 1e-9))
    return np.arange(n_steps + 1, dtype=np.float64) * dt, dt


def simulation_profile(config: SimulationConfig) -> RoadProfile:
    """The road profile the run uses: VBI-2D's grid-sampled version of step, ramp and sine
    profiles in compatible mode (:func:`~vbi_ros.core.profile.vbi2d_profile`), else the
    configured one."""
    return vbi2d_profile(config.profile) if config.options.vbi2d_compatible else config.profile


def check_profile_coverage(config: SimulationConfig, t_end: float) -> None:
    """Raise :class:`~vbi_ros.errors.ProfileError` if any wheel leaves the profile."""
    profile = simulation_profile(config)
    xs: list[FloatArray] = []
    for v in config.vehicles:
        for t in (0.0, t_end):
            xs.append(wheel_positions(v.model, v.motion, t))
    allx = np.concatenate(xs) if xs else np.zeros(1)
    check_coverage(profile, float(allx.min()), float(allx.max()))


def simulate(config: SimulationConfig,
             progress: Callable[[int, int], None] | None = None) -> SimulationResult:
    """Run the whole event and return every output. ``progress(step, n_steps)`` is called
    now and then for long runs."""
    with single_blas_thread():
        return _simulate(config, progress)


def _simulate(config: SimulationConfig,
              progress: Callable[[int, int], None] | None) -> SimulationResult:
    t, dt = time_grid(config)
    check_time_step(config, dt)
    check_profile_coverage(config, float(t[-1]))
    options = config.options
    if dt != options.dt:
        options = replace(options, dt=dt)
    beam = config.beam
    compat = options.vbi2d_compatible
    stepper = CoupledStepper(beam, simulation_profile(config), options, times=t if compat else None)
    ids = [stepper.add_vehicle(v.model, v.motion, v.name) for v in config.vehicles]
    n_t = t.size
    batches = [stepper.snapshot()]
    done = 0
    chunk = 2048
    while done < n_t - 1:
        n = min(chunk, n_t - 1 - done)
        batches.append(stepper.advance(n))
        done += n
        if progress is not None:
            progress(done, n_t - 1)
    bu = np.concatenate([b.beam_u for b in batches])
    bv = np.concatenate([b.beam_v for b in batches])
    ba = np.concatenate([b.beam_a for b in batches])
    rec = [{name: np.concatenate([getattr(b.vehicles[vid], name) for b in batches])
            for name in ("q", "qd", "qdd", "wheel_x", "wheel_profile", "wheel_on_beam", "contact_force",
                         "wheel_airborne")}
           for vid in ids]
    u_full = beam.expand(bu)
    vel_full = beam.expand(bv)
    acc_full = beam.expand(ba)
    disp_static_full, bm_static = _static_response(beam, config.vehicles, rec, n_t, strict_ends=compat)
    vehicles = []
    for v, r in zip(config.vehicles, rec):
        vehicles.append(VehicleResult(
            name=v.name, preset=v.preset, dof_names=v.model.dof_names,
            u=r["q"], v=r["qd"], a=r["qdd"],
            frequencies_hz=v.model.frequencies_hz,
            static_wheel_loads=v.model.static_wheel_loads,
            axle_spacing=v.model.axle_spacing,
            wheel_bodies=v.model.wheel_bodies,
            x=v.motion.position(t), speed=v.motion.speed(t), direction=int(v.motion.direction),
            wheel_x=r["wheel_x"], wheel_profile=r["wheel_profile"], wheel_on_beam=r["wheel_on_beam"],
            contact_force=r["contact_force"], wheel_airborne=r["wheel_airborne"],
        ))
    return SimulationResult(
        t=t, dt=dt, beam_length=beam.length, beam_x=beam.node_x, beam_supports_x=beam.support_x,
        beam_frequencies_hz=beam.frequencies_hz,
        beam_mode_shapes=beam.modes_full[0::2].T.copy(),
        beam_disp=u_full[:, 0::2], beam_rot=u_full[:, 1::2],
        beam_vel=vel_full[:, 0::2], beam_acc=acc_full[:, 0::2],
        beam_bm=beam.bending_moment(u_full), beam_shear=beam.shear(u_full),
        beam_disp_static=disp_static_full[:, 0::2], beam_bm_static=bm_static,
        vehicles=tuple(vehicles),
    )


def _static_response(beam: BeamModel, vehicles: tuple[VehicleEntry, ...],
                     rec: list[dict[str, FloatArray]], n_t: int,
                     strict_ends: bool = False) -> tuple[FloatArray, FloatArray]:
    """Quasi-static full-DOF displacement and nodal BM under the static wheel loads
    (``strict_ends``: VBI-2D's exact on-beam test)."""
    if not vehicles:
        zeros = np.zeros((n_t, beam.n_dof))
        return zeros, beam.bending_moment(zeros)
    x = np.concatenate([r["wheel_x"] for r in rec], axis=1)
    loads = np.concatenate([np.broadcast_to(-v.model.static_wheel_loads, r["wheel_x"].shape)
                            for v, r in zip(vehicles, rec)], axis=1)
    force = np.ascontiguousarray(beam.point_load_vector(x, loads, strict_ends))  # off-beam wheels: nothing
    kernel.band_solve_rows(*banded_factor(beam.stiffness), force)  # K⁻¹F, one row per time
    u = beam.expand(force)
    return u, beam.bending_moment(u)


__all__ = [
    "Direction", "SimulationConfig", "SimulationResult", "VehicleEntry", "VehicleResult",
    "event_duration", "simulate", "simulation_profile", "time_grid", "vbi2d_end_time", "vbi2d_linspace",
]
