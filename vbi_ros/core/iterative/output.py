"""A solution of the iterative procedures on the whole time grid, and its outputs in the
layout of :func:`vbi_ros.core.simulate.simulate`.

:class:`Run` holds the beam free-DOF states (n_t, n_free) [m, rad and their rates], the
vehicle DOFs of all vehicles stacked (n_t, n_v) and the tyre forces (n_t, W) [N, positive
pressing]; :func:`to_result` unstacks the vehicles and expands the beam to its full DOFs
(bending moment [N·m] sagging positive, EI·w'').
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vbi_ros.core.iterative.problem import Problem
from vbi_ros.core.simulate import SimulationResult, VehicleResult

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Run:
    """A solution on the whole grid: beam free-DOF states (n_t, n_free), vehicle DOFs
    (n_t, n_v) of all vehicles stacked, tyre forces (n_t, W)."""

    beam_u: FloatArray
    beam_v: FloatArray
    beam_a: FloatArray
    q: FloatArray
    qd: FloatArray
    qdd: FloatArray
    force: FloatArray


def to_result(problem: Problem, run: Run) -> SimulationResult:
    """The outputs of ``run`` in the layout of :func:`~vbi_ros.core.simulate.simulate`."""
    beam, t = problem.beam, problem.t
    u_full = beam.expand(run.beam_u)
    vel_full = beam.expand(run.beam_v)
    acc_full = beam.expand(run.beam_a)
    vehicles = []
    for i, v in enumerate(problem.config.vehicles):
        dof = slice(int(problem.dof_offsets[i]), int(problem.dof_offsets[i + 1]))
        wh = slice(int(problem.wheel_offsets[i]), int(problem.wheel_offsets[i + 1]))
        vehicles.append(VehicleResult(
            name=v.name, preset=v.preset, dof_names=v.model.dof_names,
            u=run.q[:, dof].copy(), v=run.qd[:, dof].copy(), a=run.qdd[:, dof].copy(),
            frequencies_hz=v.model.frequencies_hz,
            static_wheel_loads=v.model.static_wheel_loads,
            axle_spacing=v.model.axle_spacing,
            wheel_bodies=v.model.wheel_bodies,
            x=v.motion.position(t), speed=v.motion.speed(t), direction=int(v.motion.direction),
            wheel_x=problem.x[:, wh].copy(), wheel_profile=problem.h[:, wh].copy(),
            wheel_on_beam=problem.on_beam[:, wh].copy(), contact_force=run.force[:, wh].copy(),
            wheel_airborne=np.zeros(problem.on_beam[:, wh].shape, dtype=bool),  # linear contact only
        ))
    return SimulationResult(
        t=t, dt=problem.dt, beam_length=beam.length, beam_x=beam.node_x, beam_supports_x=beam.support_x,
        beam_frequencies_hz=beam.frequencies_hz,
        beam_mode_shapes=beam.modes_full[0::2].T.copy(),
        beam_disp=u_full[:, 0::2], beam_rot=u_full[:, 1::2],
        beam_vel=vel_full[:, 0::2], beam_acc=acc_full[:, 0::2],
        beam_bm=beam.bending_moment(u_full), beam_shear=beam.shear(u_full),
        beam_disp_static=problem.disp_static[:, 0::2], beam_bm_static=problem.bm_static,
        vehicles=tuple(vehicles),
    )


__all__ = ["Run", "to_result"]
