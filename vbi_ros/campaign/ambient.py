"""Ambient excitation: band-limited random forces at the deck nodes, and the bridge's response.

Units: N, m, s; displacement positive up (the forces act upwards when positive).

**Load field.** Every free vertical DOF i of the beam carries an independent force
F_i(t) = σ·√ℓ_i·g_i(t), with ``intensity`` σ [N/√m], ℓ_i [m] the node's tributary length (half
of each adjoining element) and g_i unit-variance Gaussian noise, white, band-pass filtered by a
Butterworth filter of ``order`` between ``band`` = (f_lo, f_hi) [Hz] (second-order sections,
applied forward once: causal) and scaled to unit variance (by the filter's exact noise gain
Σh², h its impulse response). So the load is white in space (the RMS total force over a length
ℓ is σ√ℓ whatever the mesh) and its one-sided power spectral density per node is

    S_F,i(f) = σ² ℓ_i |B(f)|² / ∫₀^∞ |B(f')|² df'    [N²/Hz],

flat (σ²ℓ_i/(f_hi − f_lo) within a few per cent, for a wide band) between the corner
frequencies: a micro-tremor / wind-buffeting-like broadband excitation. It is seeded (one
``numpy`` PCG64 stream per segment).

**Response.** The beam is linear with classical (Rayleigh) damping, so its response to the
ambient forces is computed exactly by modal superposition: each mode j (mass-normalised φ_j,
ω_j, ζ_j = α/(2ω_j) + βω_j/2) obeys q̈_j + 2ζ_jω_j q̇_j + ω_j² q_j = φ_jᵀF, integrated exactly
for a force held constant over each step (zero-order hold, the transfer functions discretised
by ``scipy.signal.cont2discrete`` and run by ``lfilter``). Modes up to ``mode_cutoff_factor``
× f_hi are kept (the ones above respond quasi-statically to a band-limited load: their part of
the displacement is below (f_hi/f_j)² of the static one, and nil in acceleration).

**Coupling with traffic (design choice).** The engine's kernel has no external force input
(and is not changed here); the ambient response of the *empty* bridge is computed as above and
added to the engine's traffic response (linear superposition). That is exact whenever no
vehicle is on the bridge. With vehicles on it the coupled system differs from the bare beam by
the vehicles' masses and suspensions, so the ambient part neglects a relative error of the order
of the vehicles' share of the modal mass (a 40 t truck on the 58 m / 700 t deck: up to ~6 % of
the ambient part, during the few seconds it is on the bridge; cars ~0.2 %). Cost: about
n_modes × n_steps multiply-adds plus n_nodes × n_steps random numbers (0.6–1.2 s per
10-minute segment at 400 Hz on this project's VM), against ~3 s for the coupled engine with traffic.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal
from numpy.typing import NDArray

from vbi_ros.core.beam import BeamModel

FloatArray = NDArray[np.float64]

CHUNK_ROWS = 16384
"""Rows of random numbers drawn at a time (the draw order is fixed: row by row)."""


@dataclass(frozen=True)
class AmbientSpec:
    """The ambient load field (module docstring)."""

    intensity: float = 300.0            # σ [N/√m]
    band: tuple[float, float] = (0.5, 30.0)  # Hz
    order: int = 4
    mode_cutoff_factor: float = 3.0

    @property
    def enabled(self) -> bool:
        return self.intensity > 0


@dataclass(frozen=True)
class AmbientResponse:
    """Free-DOF response (n_t, n_free) at t_k = k·dt, k = 0..n_t−1, and the forces' modal
    content (for checks)."""

    u: FloatArray
    v: FloatArray
    a: FloatArray
    n_modes: int


def tributary_lengths(beam: BeamModel) -> FloatArray:
    """ℓ_i [m] of every node (half of each adjoining element)."""
    le = np.diff(beam.node_x)
    trib = np.zeros(beam.n_nodes)
    trib[:-1] += le / 2
    trib[1:] += le / 2
    return trib


def vertical_free_dofs(beam: BeamModel) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """(node indices, free-DOF indices) of the nodes whose vertical DOF is free."""
    full = 2 * np.arange(beam.n_nodes)
    free_index = beam.full_to_free[full]
    keep = free_index < beam.n_free
    return np.flatnonzero(keep).astype(np.intp), free_index[keep].astype(np.intp)


def band_filter(spec: AmbientSpec, dt: float) -> FloatArray:
    """Second-order sections of the Butterworth band-pass, normalised to unit noise gain."""
    nyq = 0.5 / dt
    lo, hi = spec.band
    sos = scipy.signal.butter(spec.order, [lo / nyq, min(hi / nyq, 0.99)], btype="bandpass", output="sos")
    impulse = np.zeros(int(20.0 / (lo * dt)) + 1000)
    impulse[0] = 1.0
    h = scipy.signal.sosfilt(sos, impulse)
    sos = sos.copy()
    sos[0, :3] /= np.sqrt(np.sum(h * h))
    return np.asarray(sos)


def nodal_forces(beam: BeamModel, spec: AmbientSpec, dt: float, n_t: int,
                 rng: np.random.Generator) -> FloatArray:
    """Forces (n_t, n_free) [N] on the free DOFs (vertical ones only)."""
    nodes, dofs = vertical_free_dofs(beam)
    trib = tributary_lengths(beam)[nodes]
    white = np.empty((n_t, nodes.size))
    done = 0
    while done < n_t:  # drawn row by row in chunks, as ambient_modal draws them
        n = min(CHUNK_ROWS, n_t - done)
        white[done:done + n] = rng.standard_normal((n, nodes.size))
        done += n
    g = scipy.signal.sosfilt(band_filter(spec, dt), white, axis=0)
    force = np.zeros((n_t, beam.n_free))
    force[:, dofs] = (spec.intensity * np.sqrt(trib))[None, :] * g
    return force


def modal_damping(beam: BeamModel, omega: FloatArray) -> FloatArray:
    """ζ_j of the beam's Rayleigh damping at ω_j [rad/s]."""
    return beam.rayleigh_alpha / (2 * omega) + beam.rayleigh_beta * omega / 2


def _modes(beam: BeamModel, f_max: float) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.intp]]:
    """(φ (n_free, n_modes) mass-normalised, ω, ζ, kept mode indices) of the modes with f ≤ f_max."""
    freqs = beam.frequencies_hz
    keep = np.flatnonzero(freqs <= f_max).astype(np.intp)
    if keep.size == 0:
        keep = np.array([0], dtype=np.intp)
    phi = beam.modes_full[beam.free_dofs][:, keep]
    omega = 2 * np.pi * freqs[keep]
    return phi, omega, modal_damping(beam, omega), keep


def integrate_modes(p: FloatArray, omega: FloatArray, zeta: FloatArray,
                    dt: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Exact zero-order-hold response (q, q̇, q̈), each (n_t, n_modes), of the modal equations
    q̈ + 2ζω q̇ + ω² q = p from rest, ``p`` (n_t, n_modes) held constant over each step."""
    q = np.empty_like(p)
    qd = np.empty_like(p)
    for j in range(p.shape[1]):
        den = [1.0, 2 * zeta[j] * omega[j], omega[j] ** 2]
        bd, ad, _ = scipy.signal.cont2discrete(([1.0], den), dt, method="zoh")
        bv, av, _ = scipy.signal.cont2discrete(([1.0, 0.0], den), dt, method="zoh")
        q[:, j] = scipy.signal.lfilter(np.ravel(bd), ad, p[:, j])
        qd[:, j] = scipy.signal.lfilter(np.ravel(bv), av, p[:, j])
    qdd = p - 2 * zeta * omega * qd - omega ** 2 * q
    return q, qd, qdd


def modal_response(beam: BeamModel, force: FloatArray, dt: float, f_max: float) -> AmbientResponse:
    """Exact (zero-order-hold) response of the beam at rest at t = 0 to ``force`` (n_t, n_free)
    held constant over each step, by the modes with f ≤ ``f_max``."""
    phi, omega, zeta, keep = _modes(beam, f_max)
    q, qd, qdd = integrate_modes(force @ phi, omega, zeta, dt)
    return AmbientResponse(q @ phi.T, qd @ phi.T, qdd @ phi.T, int(keep.size))


def ambient_response(beam: BeamModel, spec: AmbientSpec, dt: float, n_t: int,
                     rng: np.random.Generator) -> AmbientResponse:
    """The beam's response (every free DOF) to a draw of the ambient load field (n_t samples)."""
    force = nodal_forces(beam, spec, dt, n_t, rng)
    return modal_response(beam, force, dt, spec.mode_cutoff_factor * spec.band[1])


@dataclass(frozen=True)
class ModalAmbient:
    """Modal coordinates (n_t, n_modes) of the ambient response and the kept modes' shapes
    (n_free, n_modes): the response at any DOF is a row of φ times them."""

    q: FloatArray
    qdd: FloatArray
    phi: FloatArray
    modes: NDArray[np.intp]


def ambient_modal(beam: BeamModel, spec: AmbientSpec, dt: float, n_t: int,
                  rng: np.random.Generator) -> ModalAmbient:
    """As :func:`ambient_response` but in modal coordinates and without the (n_t, n_free)
    force matrix: the band-pass filter is linear and the same at every node, so the modal
    forces are the filter applied to φᵀ(σ√ℓ ∘ white noise), formed in chunks of rows. The
    same random numbers as :func:`nodal_forces` (row by row), so the two agree to round-off."""
    phi, omega, zeta, keep = _modes(beam, spec.mode_cutoff_factor * spec.band[1])
    nodes, dofs = vertical_free_dofs(beam)
    weights = (spec.intensity * np.sqrt(tributary_lengths(beam)[nodes]))[:, None] * phi[dofs]
    white = np.empty((n_t, keep.size))
    done = 0
    while done < n_t:
        n = min(CHUNK_ROWS, n_t - done)
        white[done:done + n] = rng.standard_normal((n, nodes.size)) @ weights
        done += n
    p = scipy.signal.sosfilt(band_filter(spec, dt), white, axis=0)
    q, _, qdd = integrate_modes(p, omega, zeta, dt)
    return ModalAmbient(q, qdd, phi, keep)
