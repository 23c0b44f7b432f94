"""Newmark-β integration of one subsystem (the stacked vehicles, or the beam's free DOFs)
with constant matrices, for the iterative procedures.

M ü + C u̇ + K u = F is advanced on a fixed step with the constants of
:class:`~vbi_ros.core.newmark.NewmarkConstants` (the same scheme as the coupled solver). A state
is x = (u, u̇, ü) stacked, (3n,) or (n_t, 3n); loads F are (n,) per step, (n_t, n) per run.
Units are those of the subsystem (m, rad and their rates; N, N·m).

Small systems (n <= :data:`DENSE_STATE_MAX_DOFS`) use the amplification form
x⁺ = A·x + B·F⁺, A and B built from one Cholesky factorisation of K_eff = K + a0·M + a1·C;
larger ones solve the banded K_eff every step (its factor kept).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.sparse
from numpy.typing import NDArray

from vbi_ros.core.newmark import NewmarkConstants

FloatArray = NDArray[np.float64]

DENSE_STATE_MAX_DOFS = 200
"""Up to this many DOFs a subsystem is advanced with its dense Newmark amplification matrix
(one mat-vec per step); larger beams take a banded Cholesky solve per step."""


class SubsystemNewmark:
    """Newmark-β integration of M ü + C u̇ + K u = F with constant matrices (n × n)."""

    def __init__(self, mass: FloatArray, damping: FloatArray, stiffness: FloatArray,
                 nm: NewmarkConstants) -> None:
        self.n = n = int(stiffness.shape[0])
        self.nm = nm
        keff = stiffness + nm.a0 * mass + nm.a1 * damping
        # Read at construction, so that the threshold can be changed for a test.
        self.dense = n <= DENSE_STATE_MAX_DOFS
        if n == 0:
            self.amp = np.zeros((0, 0))
            self.gain = np.zeros((0, 0))
            return
        if self.dense:
            g = np.asarray(scipy.linalg.cho_solve(scipy.linalg.cho_factor(keff), np.eye(n)), dtype=np.float64)
            hu = g @ (nm.a0 * mass + nm.a1 * damping)
            hv = g @ (nm.a2 * mass + nm.a4 * damping)
            ha = g @ (nm.a3 * mass + nm.a5 * damping)
            eye = np.eye(n)
            au = np.hstack([hu, hv, ha])  # u⁺ = G F + au x
            aa = nm.a0 * au - np.hstack([nm.a0 * eye, nm.a2 * eye, nm.a3 * eye])  # a⁺
            av = nm.a7 * aa + np.hstack([0 * eye, eye, nm.a6 * eye])  # v⁺
            self.amp = np.ascontiguousarray(np.vstack([au, av, aa]))
            self.gain = np.ascontiguousarray(np.vstack([g, nm.a7 * nm.a0 * g, nm.a0 * g]))
        else:
            p = band_width(keff)
            band = np.zeros((p + 1, n))
            for d in range(p + 1):
                band[p - d, d:] = np.diagonal(keff, offset=d)
            self._chol = scipy.linalg.cholesky_banded(band, lower=False)
            self._mass = scipy.sparse.csr_matrix(mass)
            self._damp = scipy.sparse.csr_matrix(damping)

    def step(self, x: FloatArray, load: FloatArray) -> FloatArray:
        """State (u, u̇, ü) stacked (3n,) after one step under the load F⁺ (n,)."""
        if self.dense:
            return np.asarray(self.amp @ x + self.gain @ load, dtype=np.float64)
        nm, n = self.nm, self.n
        u, v, a = x[:n], x[n:2 * n], x[2 * n:]
        rhs = load + self._mass @ (nm.a0 * u + nm.a2 * v + nm.a3 * a) + self._damp @ (nm.a1 * u + nm.a4 * v + nm.a5 * a)
        u1 = scipy.linalg.cho_solve_banded((self._chol, False), rhs)
        a1 = nm.a0 * (u1 - u) - nm.a2 * v - nm.a3 * a
        v1 = v + nm.a6 * a + nm.a7 * a1
        return np.concatenate([u1, v1, a1])

    def run(self, x0: FloatArray, loads: FloatArray) -> FloatArray:
        """States (n_t, 3n) from ``x0`` at sample 0 under ``loads`` (n_t, n) (row 0 unused)."""
        n_t = loads.shape[0]
        out = np.empty((n_t, 3 * self.n))
        out[0] = x0
        if self.n == 0:
            return out
        if not self.dense:
            for k in range(1, n_t):
                out[k] = self.step(out[k - 1], loads[k])
            return out
        forced = loads[1:] @ self.gain.T
        amp = self.amp
        for k in range(1, n_t):
            np.dot(amp, out[k - 1], out=out[k])
            out[k] += forced[k - 1]
        return out


def band_width(a: FloatArray) -> int:
    """Largest |j − i| of the non-zero entries of ``a`` (0 for a diagonal or empty matrix)."""
    nz_i, nz_j = np.nonzero(a)
    return int(np.max(np.abs(nz_j - nz_i))) if nz_i.size else 0


def split_states(states: FloatArray, n: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(u, u̇, ü), each (..., n), of stacked states (..., 3n)."""
    return states[..., :n], states[..., n:2 * n], states[..., 2 * n:]


__all__ = ["DENSE_STATE_MAX_DOFS", "SubsystemNewmark", "band_width", "split_states"]
