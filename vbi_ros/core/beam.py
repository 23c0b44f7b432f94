"""Euler-Bernoulli finite-element beam: mesh, supports, matrices, modes and damping.

Units: x, lengths in m; E in Pa; I in m⁴; mass per length in kg/m; vertical support
stiffness in N/m, rotational in N·m/rad. DOFs per node: vertical displacement w (m, positive
up) then rotation θ = dw/dx (rad), so the global order is (w0, θ0, w1, θ1, ...).

Supports: a stiffness of ``0`` is free, ``math.inf`` is fixed (the DOF is eliminated from
the system, not penalised) and a positive finite value is a spring added to the diagonal.
The mesh always has a node at every support: the span is split at the supports and the
requested number of equal-length elements is shared among the segments in proportion to
their length (a uniform mesh whenever the supports fall on it, as in VBI-2D).

The reduced ("free") system keeps only the DOFs that are not fixed. Damping is Rayleigh,
C = αM + βK, with the given damping ratio at the first two natural frequencies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from vbi_ros.core import hermite
from vbi_ros.core.linalg import generalized_eigh
from vbi_ros.errors import ModelError, ScenarioError, field_error

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


@dataclass(frozen=True)
class Support:
    """A support at ``x`` [m] with vertical [N/m] and rotational [N·m/rad] stiffness."""

    x: float
    vertical_stiffness: float = math.inf
    rotational_stiffness: float = 0.0


@dataclass(frozen=True)
class BeamSpec:
    """Everything needed to build a :class:`BeamModel`.

    ``element_ei_factors`` and ``element_mass_factors`` (one per element, in mesh order)
    scale the uniform EI and mass per length of each element, e.g. to model damage.
    """

    length: float
    n_elements: int
    youngs_modulus: float
    second_moment_of_area: float
    mass_per_length: float
    supports: tuple[Support, ...]
    damping_ratio: float = 0.0
    element_ei_factors: tuple[float, ...] | None = None
    element_mass_factors: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        validate_beam_spec(self)

    @property
    def flexural_rigidity(self) -> float:
        """Uniform EI [N·m²]."""
        return self.youngs_modulus * self.second_moment_of_area


def simply_supported(length: float) -> tuple[Support, Support]:
    """Pinned supports at both ends of a span of ``length`` [m]."""
    return (Support(0.0), Support(length))


def _positive(name: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise field_error(ScenarioError, name, value, "must be a finite number > 0")


def validate_beam_spec(spec: BeamSpec) -> None:
    """Raise :class:`ScenarioError` naming the first invalid field of ``spec``."""
    _positive("bridge.length", spec.length)
    _positive("bridge.youngs_modulus", spec.youngs_modulus)
    _positive("bridge.second_moment_of_area", spec.second_moment_of_area)
    _positive("bridge.mass_per_length", spec.mass_per_length)
    if not isinstance(spec.n_elements, int) or spec.n_elements < 1:
        raise field_error(ScenarioError, "bridge.elements", spec.n_elements,
                          "must be an integer >= 1")
    if not (math.isfinite(spec.damping_ratio) and 0.0 <= spec.damping_ratio < 1.0):
        raise field_error(ScenarioError, "bridge.damping_ratio", spec.damping_ratio,
                          "must be in [0, 1) (0.03 means 3 %)")
    if not spec.supports:
        raise ScenarioError("bridge.supports = []: at least one support is needed "
                            "(e.g. pinned at x = 0 and x = length)")
    seen: set[float] = set()
    for i, s in enumerate(spec.supports):
        name = f"bridge.supports[{i}]"
        if not (math.isfinite(s.x) and -1e-9 * spec.length <= s.x <= spec.length * (1 + 1e-9)):
            raise field_error(ScenarioError, f"{name}.x", s.x,
                              f"must lie on the beam, 0 <= x <= {spec.length:g} m")
        for attr in ("vertical_stiffness", "rotational_stiffness"):
            k = getattr(s, attr)
            if math.isnan(k) or k < 0:
                raise field_error(ScenarioError, f"{name}.{attr}", k,
                                  "must be >= 0 (0 = free, inf = fixed, else a spring)")
        key = round(s.x / spec.length, 9)
        if key in seen:
            raise field_error(ScenarioError, f"{name}.x", s.x,
                              "two supports at the same position; combine them into one")
        seen.add(key)
    for attr in ("element_ei_factors", "element_mass_factors"):
        factors = getattr(spec, attr)
        if factors is None:
            continue
        if len(factors) != spec.n_elements:
            raise field_error(ScenarioError, f"bridge.{attr}", f"{len(factors)} values",
                              f"needs one value per element ({spec.n_elements})")
        bad = [f for f in factors if not (math.isfinite(f) and f > 0)]
        if bad:
            raise field_error(ScenarioError, f"bridge.{attr}", bad[0], "factors must be > 0")


def mesh_nodes(length: float, n_elements: int, support_x: tuple[float, ...] = ()) -> FloatArray:
    """Node positions (n_elements + 1,) [m] with a node at each support position.

    Elements are distributed over the segments between supports in proportion to their
    length (largest remainder), at least one per segment.
    """
    breaks = sorted({0.0, length, *(min(max(x, 0.0), length) for x in support_x)})
    segments = np.diff(breaks)
    if len(segments) > n_elements:
        raise field_error(ScenarioError, "bridge.elements", n_elements,
                          f"must be at least {len(segments)} to put a node at every support")
    ideal = segments / length * n_elements
    counts = np.maximum(np.floor(ideal + 1e-9).astype(int), 1)
    while counts.sum() < n_elements:
        counts[int(np.argmax(ideal - counts))] += 1
    while counts.sum() > n_elements:
        spare = np.where(counts > 1, counts - ideal, -np.inf)
        counts[int(np.argmax(spare))] -= 1
    pieces = [np.linspace(breaks[i], breaks[i + 1], counts[i] + 1)[:-1]
              for i in range(len(segments))]
    return np.concatenate([*pieces, [length]])


@dataclass(frozen=True)
class ContactRows:
    """Interpolation of the beam at points x (n_p,), in free-DOF numbering.

    ``dofs`` (n_p, 4) index the free vector, with fixed DOFs pointing at the extra slot
    ``n_free`` (always zero); ``shape`` and ``slope`` (n_p, 4) are N and dN/dx at the points;
    ``on_beam`` (n_p,) is False for points off the beam, whose rows are zero.
    """

    dofs: IntArray
    shape: FloatArray
    slope: FloatArray
    on_beam: NDArray[np.bool_]


@dataclass(frozen=True)
class BeamModel:
    """An assembled FE beam. Build it with :func:`build_beam`."""

    spec: BeamSpec
    node_x: FloatArray
    element_ei: FloatArray
    element_mass_per_length: FloatArray
    stiffness_full: FloatArray  # (n_dof, n_dof), supports' springs included
    mass_full: FloatArray
    free_dofs: IntArray
    fixed_dofs: IntArray
    full_to_free: IntArray  # (n_dof,), n_free for fixed DOFs
    stiffness: FloatArray  # reduced (n_free, n_free)
    mass: FloatArray
    damping: FloatArray
    rayleigh_alpha: float
    rayleigh_beta: float
    frequencies_hz: FloatArray  # (n_free,)
    modes_full: FloatArray  # (n_dof, n_free), mass-normalised
    _cache: dict[str, object] = field(default_factory=dict, compare=False, repr=False)

    @property
    def length(self) -> float:
        return self.spec.length

    @property
    def n_nodes(self) -> int:
        return int(self.node_x.size)

    @property
    def n_elements(self) -> int:
        return self.n_nodes - 1

    @property
    def n_dof(self) -> int:
        return 2 * self.n_nodes

    @property
    def n_free(self) -> int:
        return int(self.free_dofs.size)

    @property
    def element_length(self) -> FloatArray:
        return np.diff(self.node_x)

    @property
    def support_x(self) -> FloatArray:
        return np.array([s.x for s in self.spec.supports])

    def locate(self, x: NDArray[np.float64] | float,
               strict_ends: bool = False) -> tuple[IntArray, FloatArray, NDArray[np.bool_]]:
        """Element index, local coordinate [m] and on-beam flag of points ``x``.

        A point exactly at a node belongs to the element on its right, except x = L, which
        belongs to the last element at its right end. A point up to 1e-12·L outside an end
        counts as on the beam (at that end), so that round-off in the wheel position does not
        decide; with ``strict_ends`` it is VBI-2D's test instead (FEATURES §5, B11: off the beam
        when x < 0 or x > Lb, exactly).
        """
        xs = np.atleast_1d(np.asarray(x, dtype=np.float64))
        tol = 0.0 if strict_ends else 1e-12 * self.length
        on = (xs >= -tol) & (xs <= self.length + tol)
        elem = np.clip(np.searchsorted(self.node_x, xs, side="right") - 1, 0, self.n_elements - 1)
        local = np.clip(xs - self.node_x[elem], 0.0, self.element_length[elem])
        return elem.astype(np.intp), local, on

    def contact_rows(self, x: NDArray[np.float64] | float, strict_ends: bool = False) -> ContactRows:
        """Hermite interpolation rows at points ``x`` (see :class:`ContactRows`);
        ``strict_ends`` as in :meth:`locate`."""
        elem, local, on = self.locate(x, strict_ends)
        a = self.element_length[elem]
        shape = hermite.values(local, a) * on[:, None]
        slope = hermite.slopes(local, a) * on[:, None]
        full = 2 * elem[:, None] + np.arange(4)[None, :]
        return ContactRows(self.full_to_free[full], shape, slope, on)

    def expand(self, u_free: FloatArray) -> FloatArray:
        """Full DOF vector(s) from free ones: (..., n_free) -> (..., n_dof), fixed = 0."""
        out = np.zeros((*u_free.shape[:-1], self.n_dof))
        for full_lo, free_lo, length in self._free_runs:
            out[..., full_lo:full_lo + length] = u_free[..., free_lo:free_lo + length]
        return out

    @cached_property
    def _free_runs(self) -> tuple[tuple[int, int, int], ...]:
        """Runs of consecutive free DOFs: (first full DOF, first free DOF, length)."""
        fd = self.free_dofs
        starts = np.concatenate([[0], np.flatnonzero(np.diff(fd) != 1) + 1]).astype(int)
        ends = np.append(starts[1:], fd.size)
        return tuple((int(fd[a]), int(a), int(b - a)) for a, b in zip(starts, ends) if b > a)

    @cached_property
    def _stiffness_cho(self) -> FloatArray:
        return np.asarray(np.linalg.cholesky(self.stiffness), dtype=np.float64)  # lower L, K = L Lᵀ

    def static_solve(self, force_free: FloatArray) -> FloatArray:
        """Static displacement K⁻¹F for free-DOF loads (n_free,) or (n_free, n_cases)."""
        low = self._stiffness_cho
        return np.asarray(np.linalg.solve(low.T, np.linalg.solve(low, force_free)), dtype=np.float64)

    def bending_moment(self, u_full: FloatArray, nodal_average: bool = True) -> FloatArray:
        """Nodal bending moment EI·w'' [N·m] for displacements (..., n_dof) -> (..., n_nodes).

        ``nodal_average``: interior nodes average the two adjacent element-end values
        (VBI-2D ``calc_mode_BM = 1``); otherwise each node takes the left end of the element
        on its right and the last node the right end of the last element.
        """
        a = self.element_length
        left = hermite.curvatures(np.zeros_like(a), a) * self.element_ei[:, None]
        right = hermite.curvatures(a, a) * self.element_ei[:, None]
        return self._nodal_from_ends(u_full, left, right, nodal_average)

    def shear(self, u_full: FloatArray, nodal_average: bool = True) -> FloatArray:
        """Nodal shear force EI·w''' [N] (constant per element), (..., n_dof) -> (..., n_nodes)."""
        d3 = hermite.third_derivatives(self.element_length) * self.element_ei[:, None]
        return self._nodal_from_ends(u_full, d3, d3, nodal_average)

    def _nodal_from_ends(self, u_full: FloatArray, left: FloatArray, right: FloatArray,
                         nodal_average: bool) -> FloatArray:
        # DOF j of every element as a strided view (..., n_el): no gather of (..., n_el, 4).
        ue = [u_full[..., j:j + 2 * self.n_elements:2] for j in range(4)]
        at_left = ue[0] * left[:, 0] + ue[1] * left[:, 1] + ue[2] * left[:, 2] + ue[3] * left[:, 3]
        at_right = ue[0] * right[:, 0] + ue[1] * right[:, 1] + ue[2] * right[:, 2] + ue[3] * right[:, 3]
        out = np.empty((*u_full.shape[:-1], self.n_nodes))
        if nodal_average:
            out[..., 0] = at_left[..., 0]
            out[..., -1] = at_right[..., -1]
            out[..., 1:-1] = 0.5 * (at_right[..., :-1] + at_left[..., 1:])
        else:
            out[..., :-1] = at_left
            out[..., -1] = at_right[..., -1]
        return out

    def point_load_vector(self, x: FloatArray, force: FloatArray, strict_ends: bool = False) -> FloatArray:
        """Consistent free-DOF load vector(s) of point forces ``force`` [N, positive up] at ``x``.

        ``x`` and ``force`` have shape (..., n_p); the result is (..., n_free). ``strict_ends``
        as in :meth:`locate`.
        """
        xs = np.asarray(x, dtype=np.float64)
        rows = self.contact_rows(xs.reshape(-1), strict_ends)
        lead = xs.shape[:-1]
        n_p = xs.shape[-1] if xs.ndim else 1
        vals = rows.shape.reshape(*lead, n_p, 4) * np.asarray(force).reshape(*lead, n_p, 1)
        n_cases = int(np.prod(lead, dtype=int))
        width = self.n_free + 1
        dofs = rows.dofs.reshape(n_cases, n_p * 4)
        flat = (np.arange(n_cases)[:, None] * width + dofs).reshape(-1)
        out = np.bincount(flat, weights=vals.reshape(-1), minlength=n_cases * width)
        return np.asarray(out.reshape(n_cases, width)[:, :-1].reshape(*lead, self.n_free), dtype=np.float64)


def _low_modes_first(k: FloatArray, m: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Eigenvalues λ (ascending) and mass-normalised modes of K v = λ M v, from M v = μ K v."""
    try:
        mu, vecs = generalized_eigh(m, k)
    except (np.linalg.LinAlgError, ValueError):  # K not positive definite: a mechanism
        return np.array([0.0]), np.zeros((k.shape[0], 1))
    mu, vecs = mu[::-1], vecs[:, ::-1]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        lam = 1.0 / mu
    vecs = vecs * np.sqrt(np.abs(lam))[None, :]
    return lam, np.ascontiguousarray(vecs)


def build_beam(spec: BeamSpec) -> BeamModel:
    """Assemble the FE beam of ``spec``; raise :class:`ModelError` for a mechanism."""
    node_x = mesh_nodes(spec.length, spec.n_elements, tuple(s.x for s in spec.supports))
    n_el = node_x.size - 1
    ei = np.full(n_el, spec.flexural_rigidity)
    rho = np.full(n_el, spec.mass_per_length)
    if spec.element_ei_factors is not None:
        ei = ei * np.asarray(spec.element_ei_factors)
    if spec.element_mass_factors is not None:
        rho = rho * np.asarray(spec.element_mass_factors)
    n_dof = 2 * node_x.size
    k_full = np.zeros((n_dof, n_dof))
    m_full = np.zeros((n_dof, n_dof))
    for e, a in enumerate(np.diff(node_x)):
        sl = slice(2 * e, 2 * e + 4)
        k_full[sl, sl] += hermite.element_stiffness(float(ei[e]), float(a))
        m_full[sl, sl] += hermite.element_mass(float(rho[e]), float(a))
    fixed: list[int] = []
    for s in spec.supports:
        node = int(np.argmin(np.abs(node_x - s.x)))
        for dof, k in ((2 * node, s.vertical_stiffness), (2 * node + 1, s.rotational_stiffness)):
            if math.isinf(k):
                fixed.append(dof)
            elif k > 0:
                k_full[dof, dof] += k
    fixed_dofs = np.array(sorted(set(fixed)), dtype=np.intp)
    is_free = np.ones(n_dof, dtype=bool)
    is_free[fixed_dofs] = False
    free_dofs = np.flatnonzero(is_free).astype(np.intp)  # (np.setdiff1d pulls in numpy.ma: 0.1 s)
    full_to_free = np.full(n_dof, free_dofs.size, dtype=np.intp)
    full_to_free[free_dofs] = np.arange(free_dofs.size)
    k_red = k_full[np.ix_(free_dofs, free_dofs)]
    m_red = m_full[np.ix_(free_dofs, free_dofs)]
    for matrix, what in ((k_red, "stiffness (EI/a^3 terms)"), (m_red, "mass (rho*a terms)")):
        if not np.all(np.isfinite(matrix)):
            raise ModelError(f"bridge: the {what} matrix overflows float64 (EI = "
                             f"{float(np.max(ei)):.3g} N·m², mass = {float(np.max(rho)):.3g} kg/m); "
                             "check youngs_modulus, second_moment_of_area and mass_per_length")
    # K is ill-conditioned on fine meshes (cond ~ n^4): solving M v = μ K v (μ = 1/λ) gives the
    # low modes with a relative error of ε·cond(K) at worst, where the direct K v = λ M v loses
    # ε·λ_max/λ_1 (1e-8 on f1 at 100 elements, 1.8e-5 at 800; 6e-10 and 1.2e-6 this way). The
    # vectors come K-normalised; scaled by √λ they are mass-normalised (vᵀ M v = 1).
    eigvals, vecs = _low_modes_first(k_red, m_red)
    # A rigid-body motion w = a + b·x is left free unless the supports restrain both a and b
    # (rank 2). That is decided on the supports, not on the spectrum: the ratio of the lowest
    # to the highest eigenvalue of a sound beam falls like (π/n)^4/1e4, below 1e-12 from about
    # 300 elements on, so no fixed eigenvalue threshold separates a fine mesh from a mechanism.
    restraints = [(1.0, s.x / spec.length) for s in spec.supports if s.vertical_stiffness > 0]
    restraints += [(0.0, 1.0) for s in spec.supports if s.rotational_stiffness > 0]
    free_rigid = not restraints or np.linalg.matrix_rank(np.array(restraints)) < 2
    if np.any(ei <= 0):
        bad = int(np.flatnonzero(ei <= 0)[0])
        raise ModelError(f"bridge: element {bad} (x = {node_x[bad]:.3f}..{node_x[bad + 1]:.3f} m) has "
                         f"EI = {float(ei[bad]):.3g} N·m²: must be > 0 (check the damage zones)")
    if free_rigid or not eigvals[0] > 0:
        raise ModelError(
            "bridge.supports: the beam is a mechanism (it can move as a rigid body); "
            "give at least two supports vertical stiffness, or fix the rotation of one "
            f"(supports at x = {[s.x for s in spec.supports]})"
        )
    omega = np.sqrt(eigvals)
    modes_full = np.zeros((n_dof, free_dofs.size))
    modes_full[free_dofs] = vecs
    alpha = beta = 0.0
    if spec.damping_ratio > 0:
        w1 = omega[0]
        w2 = omega[1] if omega.size > 1 else omega[0]
        alpha = 2 * spec.damping_ratio * w1 * w2 / (w1 + w2)
        beta = 2 * spec.damping_ratio / (w1 + w2)
    return BeamModel(
        spec=spec,
        node_x=node_x,
        element_ei=ei,
        element_mass_per_length=rho,
        stiffness_full=k_full,
        mass_full=m_full,
        free_dofs=free_dofs,
        fixed_dofs=fixed_dofs,
        full_to_free=full_to_free,
        stiffness=k_red,
        mass=m_red,
        damping=alpha * m_red + beta * k_red,
        rayleigh_alpha=alpha,
        rayleigh_beta=beta,
        frequencies_hz=omega / (2 * np.pi),
        modes_full=modes_full,
    )
