"""Physical signals at sensor positions, from beam and vehicle states.

Units: displacement m (positive up), acceleration m/s² (positive up), strain m/m (positive in
tension), angular rate rad/s. Arrays of states are (n, n_dof) over n instants; the probes
return (n, n_sensors).

Strain: a gauge at distance ``c`` below the neutral axis (``c > 0`` on the soffit) of a beam
with curvature κ = w'' reads ε = c·κ, so a sagging moment stretches the soffit. A gauge of
length L_g centred at x reads the average, ε̄ = c·(θ(x + L_g/2) − θ(x − L_g/2))/L_g, which the
Hermite interpolation of the nodal rotations gives exactly.

Accelerometers follow REP-145: the z axis points up and the reading includes gravity, so a
sensor at rest reads +g.

Every reading is a fixed sequence of elementwise products and sums over the DOFs it weighs
(no BLAS or einsum, whose summation order can change with the number of instants), so an
instant's reading does not depend on the batch it comes in: a whole record and one batch
per publication give the same bits.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from vbi_ros.core import hermite
from vbi_ros.core.beam import BeamModel
from vbi_ros.core.vehicle import GRAVITY, VehicleModel

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


@dataclass(frozen=True)
class _Rows:
    dofs: IntArray  # (p, 4) full-DOF indices
    weights: FloatArray  # (p, 4)

    def apply(self, u_full: FloatArray) -> FloatArray:
        """Σ_j weights[p, j]·u_full[:, dofs[p, j]], summed in j order: (n, n_dof) -> (n, p)."""
        out = u_full[:, self.dofs[:, 0]] * self.weights[:, 0]
        for j in range(1, self.dofs.shape[1]):
            out += u_full[:, self.dofs[:, j]] * self.weights[:, j]
        return out

    def on_free(self, full_to_free: IntArray, n_free: int) -> _Rows:
        """The same rows over free-DOF arrays (n, n_free): ``full_to_free`` (n_dof,) maps a full
        DOF to its free index (``n_free`` for a fixed one, which then weighs nothing)."""
        idx = full_to_free[self.dofs]
        fixed = idx >= n_free
        return _Rows(np.where(fixed, 0, idx).astype(np.intp), np.where(fixed, 0.0, self.weights))


def _combine(q: FloatArray, row: FloatArray) -> FloatArray:
    """q @ row (n, n_dof) -> (n,) as a sum over the nonzero entries of ``row`` in DOF order."""
    out = np.zeros(q.shape[0])
    for j in np.flatnonzero(row):
        out += q[:, j] * row[j]
    return out


def _rows(beam: BeamModel, x: FloatArray, kind: str) -> _Rows:
    elem, local, _ = beam.locate(x)
    a = beam.element_length[elem]
    weights = {"value": hermite.values, "slope": hermite.slopes, "curvature": hermite.curvatures}[kind](local, a)
    dofs = 2 * elem[:, None] + np.arange(4)[None, :]
    return _Rows(dofs.astype(np.intp), weights)


@dataclass(frozen=True)
class BridgeProbe:
    """Displacement/acceleration at points ``x`` [m] and strain at gauges on the beam."""

    displacement_rows: _Rows
    strain_left: _Rows
    strain_right: _Rows
    strain_point: _Rows
    gauge_length: FloatArray
    neutral_axis_distance: FloatArray
    free_dofs_input: bool = False  # True: reads free-DOF arrays (see :meth:`on_free_dofs`)

    @classmethod
    def build(cls, beam: BeamModel, x: FloatArray, gauge_length: FloatArray | None = None,
              neutral_axis_distance: FloatArray | None = None) -> BridgeProbe:
        """Probe at ``x`` (p,); ``gauge_length`` (p,) [m] (0 = point gauge) and
        ``neutral_axis_distance`` (p,) [m] are used by :meth:`strain`."""
        xs = np.asarray(x, dtype=np.float64)
        lg = np.zeros_like(xs) if gauge_length is None else np.asarray(gauge_length, dtype=np.float64)
        c = np.ones_like(xs) if neutral_axis_distance is None else np.asarray(neutral_axis_distance, dtype=np.float64)
        left = np.clip(xs - lg / 2, 0.0, beam.length)
        right = np.clip(xs + lg / 2, 0.0, beam.length)
        return cls(_rows(beam, xs, "value"), _rows(beam, left, "slope"), _rows(beam, right, "slope"),
                   _rows(beam, xs, "curvature"), right - left, c)

    def on_free_dofs(self, beam: BeamModel) -> BridgeProbe:
        """This probe reading free-DOF arrays (n, n_free), as the engine's batches hold them,
        instead of full ones (n, n_dof): no expansion to the full DOF vector per batch. The
        readings are those of the full-DOF probe (a fixed DOF contributes a zero either way)."""
        if self.free_dofs_input:
            return self
        n_free = int(beam.free_dofs.size)
        f2f = beam.full_to_free
        return replace(self, displacement_rows=self.displacement_rows.on_free(f2f, n_free),
                       strain_left=self.strain_left.on_free(f2f, n_free),
                       strain_right=self.strain_right.on_free(f2f, n_free),
                       strain_point=self.strain_point.on_free(f2f, n_free), free_dofs_input=True)

    def displacement(self, u_full: FloatArray) -> FloatArray:
        """Vertical displacement (n, p) [m] from full-DOF displacements (n, n_dof)."""
        return self.displacement_rows.apply(u_full)

    def acceleration(self, a_full: FloatArray, include_gravity: bool = True) -> FloatArray:
        """Accelerometer reading (n, p) [m/s²] from full-DOF accelerations (n, n_dof)."""
        return self.displacement_rows.apply(a_full) + (GRAVITY if include_gravity else 0.0)

    def strain(self, u_full: FloatArray) -> FloatArray:
        """Strain (n, p) [m/m] of the gauges from full-DOF displacements (n, n_dof)."""
        point = self.strain_point.apply(u_full)
        lg = self.gauge_length
        safe = np.where(lg > 0, lg, 1.0)
        averaged = (self.strain_right.apply(u_full) - self.strain_left.apply(u_full)) / safe
        curvature = np.where(lg > 0, averaged, point)
        return curvature * self.neutral_axis_distance


@dataclass(frozen=True)
class VehicleProbe:
    """Body IMU and axle accelerometer signals of one vehicle.

    The IMU sits at the centre of gravity of body ``body`` (the first body by default; a
    body-less sprung mass uses its single mass). Pitch rate is about the lateral (y) axis of
    REP-103 (x forward, y left, z up), positive nose down, i.e. the rear rising.
    """

    heave_row: FloatArray  # (n_dof,)
    pitch_row: FloatArray  # (n_dof,)
    axle_rows: FloatArray  # (n_axles, n_dof)

    @classmethod
    def build(cls, model: VehicleModel, body: int = 0) -> VehicleProbe:
        n = model.n_dof
        axle_idx = [model.dof_names.index(f"axle{j + 1}_vertical") for j in range(len(model.spec.axles))]
        axle_rows = np.zeros((len(axle_idx), n))
        axle_rows[np.arange(len(axle_idx)), axle_idx] = 1.0
        if model.spec.bodies:
            heave = model.body_vertical_rows[body]
            pitch = model.body_pitch_rows[body]
        else:
            heave = axle_rows[0]
            pitch = np.zeros(n)
        return cls(heave, pitch, axle_rows)

    def body_acceleration(self, qdd: FloatArray) -> FloatArray:
        """IMU z reading (n,) [m/s²], gravity included."""
        return _combine(qdd, self.heave_row) + GRAVITY

    def pitch_rate(self, qd: FloatArray) -> FloatArray:
        """Angular rate about y (n,) [rad/s]."""
        return _combine(qd, self.pitch_row)

    def axle_accelerations(self, qdd: FloatArray) -> FloatArray:
        """Axle accelerometer readings (n, n_axles) [m/s²], gravity included."""
        out = np.empty((qdd.shape[0], self.axle_rows.shape[0]))
        for k, row in enumerate(self.axle_rows):
            out[:, k] = _combine(qdd, row)
        return out + GRAVITY
