"""Planar multi-body road vehicles assembled from bodies, hitches, suspensions and tyres.

Geometry is given in the vehicle frame: longitudinal offsets are in metres, measured
**rearward** (towards the back of the vehicle) from a reference point named in each field.
Vertical displacements are positive up; a pitch rotation θ is positive when the rear rises,
so the vertical displacement of a point at rearward offset ``s`` of a body is y + s·θ
(this is VBI-2D's convention for its right-to-left reference geometry).

Degrees of freedom, in this order (VBI-2D's order for its shipped models):
vertical displacement of the first body, pitch of each body that has a pitch inertia, vertical
displacement of each axle (or axle group), pitch of each axle group that carries more than
one tyre. A hitched (articulated) body has no vertical DOF of its own: its hitch point moves
with the point of the body in front it is hitched to.

The matrices follow from the kinetic and strain energy (the VEqMon2D formulation):
M = Σ m_b Y_b Y_bᵀ + I_b Θ_b Θ_bᵀ + Σ m_g e_g e_gᵀ + I_g ...,
K = Σ k_s s_j s_jᵀ + Σ k_t w_k w_kᵀ (C alike), where Y_b, Θ_b, s_j and w_k are the
derivatives of body heave, body pitch, suspension extension and tyre-point displacement with
respect to the DOF vector. The DOFs are measured from static equilibrium on a flat rigid road.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vbi_ros.core.linalg import generalized_eigh
from vbi_ros.errors import ModelError, ScenarioError, field_error

FloatArray = NDArray[np.float64]

GRAVITY = 9.81
"""Magnitude of the gravitational acceleration [m/s²] (it acts downward)."""


@dataclass(frozen=True)
class Hitch:
    """Articulation of a body to the body ``parent`` in front of it.

    ``x_on_parent``: rearward offset of the hitch from the parent's centre of gravity [m];
    ``x_on_body``: rearward offset of the hitch from this body's centre of gravity [m]
    (negative: the hitch is ahead of the centre of gravity, as for a semitrailer's kingpin).
    """

    parent: int
    x_on_parent: float
    x_on_body: float


@dataclass(frozen=True)
class Body:
    """A rigid body: ``mass`` [kg], ``pitch_inertia`` [kg·m²] about its centre of gravity.

    ``pitch_inertia=None`` gives a body without a pitch DOF (a quarter car's body).
    """

    mass: float
    pitch_inertia: float | None = None
    hitch: Hitch | None = None


@dataclass(frozen=True)
class Tyre:
    """A tyre (wheel contact point) of an axle group.

    ``offset``: rearward offset from the centre of its axle group [m] (0 for a single axle);
    ``stiffness`` [N/m] and ``damping`` [N·s/m] of the tyre.
    """

    stiffness: float
    damping: float = 0.0
    offset: float = 0.0


@dataclass(frozen=True)
class Axle:
    """An axle, or an axle group on one suspension, with its tyres.

    ``body`` is the index of the body carrying the suspension (``None`` for a vehicle with
    no bodies: a sprung-mass oscillator resting on its tyre), ``x`` the rearward offset of the
    suspension from that body's centre of gravity [m], ``mass`` [kg] the unsprung mass and
    ``pitch_inertia`` [kg·m²] that of a group with several tyres.
    """

    mass: float
    tyres: tuple[Tyre, ...]
    body: int | None = 0
    x: float = 0.0
    suspension_stiffness: float = 0.0
    suspension_damping: float = 0.0
    pitch_inertia: float = 0.0


@dataclass(frozen=True)
class VehicleSpec:
    """A vehicle description: its bodies and axles (see the module docstring)."""

    bodies: tuple[Body, ...]
    axles: tuple[Axle, ...]
    name: str = "vehicle"
    model: str = "custom"


@dataclass(frozen=True)
class VehicleModel:
    """Assembled vehicle. Arrays: n = number of DOFs, n_w = number of wheels (tyres).

    ``wheel_rows`` (n_w, n) maps the DOFs to the vertical displacement of each tyre point;
    ``static_wheel_loads`` (n_w,) [N] are positive pressing on the road; ``axle_spacing``
    (n_w,) [m] is each wheel's distance behind the front wheel.
    ``body_vertical_rows``/``body_pitch_rows`` (n_bodies, n) give each body's heave and pitch.
    """

    spec: VehicleSpec
    dof_names: tuple[str, ...]
    mass: FloatArray
    damping: FloatArray
    stiffness: FloatArray
    wheel_rows: FloatArray
    tyre_stiffness: FloatArray
    tyre_damping: FloatArray
    static_wheel_loads: FloatArray
    axle_spacing: FloatArray
    body_vertical_rows: FloatArray
    body_pitch_rows: FloatArray
    body_offsets: FloatArray
    frequencies_hz: FloatArray

    @property
    def n_dof(self) -> int:
        return len(self.dof_names)

    @property
    def n_wheels(self) -> int:
        return int(self.tyre_stiffness.size)

    @property
    def wheel_bodies(self) -> tuple[int, ...]:
        """0-based index of the body carrying each wheel (-1 for a body-less oscillator)."""
        return tuple(-1 if a.body is None else a.body for a in self.spec.axles for _ in a.tyres)

    @property
    def wheelbase(self) -> float:
        """Distance from the front to the rear wheel [m]."""
        return float(self.axle_spacing[-1])

    @property
    def total_mass(self) -> float:
        return sum(b.mass for b in self.spec.bodies) + sum(a.mass for a in self.spec.axles)

    @property
    def gross_weight(self) -> float:
        """Sum of the static wheel loads [N] (= total mass × g)."""
        return float(self.static_wheel_loads.sum())


def _check(name: str, value: float, *, positive: bool) -> None:
    ok = math.isfinite(value) and (value > 0 if positive else value >= 0)
    if not ok:
        raise field_error(ScenarioError, name, value,
                          "must be a finite number > 0" if positive else "must be finite and >= 0")


def _validate(spec: VehicleSpec, where: str) -> None:
    if not spec.axles:
        raise ScenarioError(f"{where}.axles = []: a vehicle needs at least one axle with a tyre")
    for i, b in enumerate(spec.bodies):
        _check(f"{where}.bodies[{i}].mass", b.mass, positive=True)
        if b.pitch_inertia is not None:
            _check(f"{where}.bodies[{i}].pitch_inertia", b.pitch_inertia, positive=True)
        if i == 0 and b.hitch is not None:
            raise field_error(ScenarioError, f"{where}.bodies[0].hitch", b.hitch,
                              "the first body cannot be hitched to another")
        if i > 0:
            if b.hitch is None:
                raise field_error(ScenarioError, f"{where}.bodies[{i}].hitch", None,
                                  "every body after the first must be hitched to a body in front")
            if not 0 <= b.hitch.parent < i:
                raise field_error(ScenarioError, f"{where}.bodies[{i}].hitch.parent",
                                  b.hitch.parent, f"must be the index of an earlier body (0..{i - 1})")
            if b.pitch_inertia is None:
                raise field_error(ScenarioError, f"{where}.bodies[{i}].pitch_inertia", None,
                                  "a hitched body must have a pitch inertia > 0")
    for j, a in enumerate(spec.axles):
        at = f"{where}.axles[{j}]"
        _check(f"{at}.mass", a.mass, positive=True)
        if spec.bodies:
            if a.body is None or not 0 <= a.body < len(spec.bodies):
                raise field_error(ScenarioError, f"{at}.body", a.body,
                                  f"must be the index of a body (0..{len(spec.bodies) - 1})")
            _check(f"{at}.suspension_stiffness", a.suspension_stiffness, positive=True)
            _check(f"{at}.suspension_damping", a.suspension_damping, positive=False)
        elif a.body is not None:
            raise field_error(ScenarioError, f"{at}.body", a.body,
                              "the vehicle has no bodies, so an axle cannot hang from one (use null)")
        if not a.tyres:
            raise ScenarioError(f"{at}.tyres = []: every axle needs at least one tyre")
        for k, t in enumerate(a.tyres):
            _check(f"{at}.tyres[{k}].stiffness", t.stiffness, positive=True)
            _check(f"{at}.tyres[{k}].damping", t.damping, positive=False)
            if not math.isfinite(t.offset):
                raise field_error(ScenarioError, f"{at}.tyres[{k}].offset", t.offset, "must be finite")
        if len(a.tyres) > 1:
            _check(f"{at}.pitch_inertia", a.pitch_inertia, positive=True)


def build_vehicle(spec: VehicleSpec, where: str = "vehicle") -> VehicleModel:
    """Assemble the matrices of ``spec``. ``where`` prefixes field names in error messages."""
    _validate(spec, where)
    names: list[str] = []
    index: dict[tuple[str, int], int] = {}

    def add(kind: str, i: int, label: str) -> None:
        index[(kind, i)] = len(names)
        names.append(label)

    if spec.bodies:
        add("body_y", 0, "body1_vertical")
    for i, b in enumerate(spec.bodies):
        if b.pitch_inertia is not None:
            add("body_th", i, f"body{i + 1}_pitch")
    for j in range(len(spec.axles)):
        add("axle_y", j, f"axle{j + 1}_vertical")
    for j, a in enumerate(spec.axles):
        if len(a.tyres) > 1:
            add("axle_th", j, f"axle{j + 1}_pitch")
    n = len(names)

    def unit(kind: str, i: int) -> FloatArray:
        v = np.zeros(n)
        if (kind, i) in index:
            v[index[(kind, i)]] = 1.0
        return v

    # Kinematics of the bodies: heave and pitch rows, CoG offsets from body 0's CoG.
    body_y: list[FloatArray] = []
    body_th: list[FloatArray] = []
    body_s: list[float] = []
    for i, b in enumerate(spec.bodies):
        th = unit("body_th", i)
        if b.hitch is None:
            y = unit("body_y", 0)
            s = 0.0
        else:
            p = b.hitch.parent
            y = body_y[p] + b.hitch.x_on_parent * body_th[p] - b.hitch.x_on_body * th
            s = body_s[p] + b.hitch.x_on_parent - b.hitch.x_on_body
        body_y.append(y)
        body_th.append(th)
        body_s.append(s)

    mass = np.zeros((n, n))
    stiff = np.zeros((n, n))
    damp = np.zeros((n, n))
    gravity_dir = np.zeros(n)  # Σ m ∂y/∂q: generalised weight per unit g
    for b, y, th in zip(spec.bodies, body_y, body_th):
        mass += b.mass * np.outer(y, y)
        if b.pitch_inertia is not None:
            mass += b.pitch_inertia * np.outer(th, th)
        gravity_dir += b.mass * y
    wheel_rows: list[FloatArray] = []
    kt: list[float] = []
    ct: list[float] = []
    wheel_s: list[float] = []
    for j, a in enumerate(spec.axles):
        ya = unit("axle_y", j)
        tha = unit("axle_th", j)
        mass += a.mass * np.outer(ya, ya) + a.pitch_inertia * np.outer(tha, tha)
        gravity_dir += a.mass * ya
        if a.body is not None:
            bi = a.body
            ext = body_y[bi] + a.x * body_th[bi] - ya
            stiff += a.suspension_stiffness * np.outer(ext, ext)
            damp += a.suspension_damping * np.outer(ext, ext)
            s_axle = body_s[bi] + a.x
        else:
            s_axle = 0.0
        for t in a.tyres:
            w = ya + t.offset * tha
            stiff += t.stiffness * np.outer(w, w)
            damp += t.damping * np.outer(w, w)
            wheel_rows.append(w)
            kt.append(t.stiffness)
            ct.append(t.damping)
            wheel_s.append(s_axle + t.offset)
    spacing = np.asarray(wheel_s) - wheel_s[0]
    if np.any(np.diff(spacing) < -1e-12):
        raise field_error(ScenarioError, f"{where}.axles", [round(s, 3) for s in wheel_s],
                          "axles and tyres must be listed from the front to the rear of the vehicle")
    try:
        eig = generalized_eigh(stiff, mass)[0]
    except np.linalg.LinAlgError as exc:
        raise ModelError(f"{where}: the mass matrix is singular ({exc}); every DOF needs mass") from exc
    if eig[0] <= 1e-9 * eig[-1]:
        raise ModelError(
            f"{where}: the vehicle has a floating part (a body or axle not held by springs); "
            "check that every body carries a suspension and every suspension an axle with a tyre")
    rows = np.asarray(wheel_rows)
    kt_arr = np.asarray(kt)
    # Static equilibrium under gravity (weight = −g·gravity_dir): q_s = K⁻¹(−g·gravity_dir).
    q_static = np.linalg.solve(stiff, -GRAVITY * gravity_dir)
    loads = -kt_arr * (rows @ q_static)
    return VehicleModel(
        spec=spec,
        dof_names=tuple(names),
        mass=mass,
        damping=damp,
        stiffness=stiff,
        wheel_rows=rows,
        tyre_stiffness=kt_arr,
        tyre_damping=np.asarray(ct),
        static_wheel_loads=loads,
        axle_spacing=spacing,
        body_vertical_rows=np.asarray(body_y).reshape(len(spec.bodies), n),
        body_pitch_rows=np.asarray(body_th).reshape(len(spec.bodies), n),
        body_offsets=np.asarray(body_s) - wheel_s[0],
        frequencies_hz=np.sqrt(np.maximum(eig, 0.0)) / (2 * np.pi),
    )
