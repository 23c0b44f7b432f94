"""Moving-load mode (``interaction=False``) of the iterative procedures: nothing to iterate.

The vehicles ride on the rigid road (z = h, ż = ḣ) over the whole grid; their tyre forces
[N, positive pressing] load the beam, which starts from the static solution of the first
forces, at rest. One pass, reported as one iteration.
"""

from __future__ import annotations

import numpy as np

from vbi_ros.core.iterative.integrator import split_states
from vbi_ros.core.iterative.output import Run
from vbi_ros.core.iterative.problem import Problem


def moving_loads(problem: Problem) -> Run:
    """Vehicles on the rigid road, their forces on the beam."""
    p = problem
    xv = p.veh.run(p.vehicle_x0_prescribed(), p.road_input(p.h, p.h_rate))
    q, qd, qdd = split_states(xv, p.nv)
    force = p.forces(q, qd, p.h, p.h_rate)
    loads = p.beam_loads(force)
    x0 = np.concatenate([p.beam.static_solve(loads[0]), np.zeros(2 * p.nb)])
    u, v, a = split_states(p.beam_nm.run(x0, loads), p.nb)
    return Run(u, v, a, q, qd, qdd, force)


__all__ = ["moving_loads"]
