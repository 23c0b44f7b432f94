"""Output-only temperature compensation by principal component analysis (PCA) of the
identified frequencies, after A.-M. Yan, G. Kerschen, P. De Boe and J.-C. Golinval,
"Structural damage diagnosis under varying environmental conditions — Part I: a linear
analysis", Mech. Syst. Signal Process. 19 (2005) 847–864.

Features: the relative frequencies x = f/f̄ − 1 (p modes, f̄ the training means, so every mode
counts by its relative change). On the n training segments, the sample covariance
C = XᵀX/(n − 1) = P Λ Pᵀ (eigenvalues λ₁ ≥ … ≥ λ_p). The environment moves all the frequencies
together, so it lives in the first k principal directions P_k (a uniform E(T) scales every
frequency of the beam by the same √(E/E0): one direction, even on the frozen branch); the
environmental part of a segment is x̂ = P_k P_kᵀ x, its frequencies f̂ = f̄(1 + x̂). What is left
are the scores of the minor components t_r = P_rᵀ x (P_r the last p − k columns). Yan et al.
use the residual norm ‖x − x̂‖²; here the novelty index is its Mahalanobis form, Hotelling's
T² = Σ_{j>k} t_j²/λ_j, the residual scores whitened by their training variances (each minor
direction counts by its own noise; with a p − k dimensional F control limit, as the
regression's). No temperature is read: a damage that moves the frequencies along P_k (e.g. a
uniform stiffness loss) looks like weather and is not seen.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PcaModel:
    """A PCA compensation fitted on training frequencies (module docstring)."""

    scale: FloatArray       # f̄ (p,) [Hz], the training means
    directions: FloatArray  # P (p, p), columns by decreasing training variance
    variances: FloatArray   # λ (p,) [-²]
    k: int                  # environmental components removed

    @property
    def explained(self) -> FloatArray:
        """Share of the training variance of each component."""
        return np.asarray(self.variances / self.variances.sum(), dtype=float)

    def features(self, f: FloatArray) -> FloatArray:
        """x = f/f̄ − 1 of frequencies ``f`` (n, p) [Hz]."""
        return np.asarray(f / self.scale - 1.0, dtype=float)

    def environmental(self, f: FloatArray) -> FloatArray:
        """f̂ = f̄(1 + P_k P_kᵀ x) [Hz]: the part of ``f`` the first k components explain."""
        pk = self.directions[:, :self.k]
        return np.asarray(self.scale * (1.0 + self.features(f) @ pk @ pk.T), dtype=float)

    def minor_scores(self, f: FloatArray) -> FloatArray:
        """t_r = P_rᵀ x (n, p − k)."""
        return np.asarray(self.features(f) @ self.directions[:, self.k:], dtype=float)

    def t2(self, f: FloatArray) -> FloatArray:
        """Hotelling T² of the minor scores, Σ t_j²/λ_j (n,)."""
        t = self.minor_scores(f)
        return np.asarray(np.sum(t * t / self.variances[self.k:], axis=1), dtype=float)

    @property
    def metric(self) -> FloatArray:
        """M with T² = xᵀ M x: P_r Λ_r⁻¹ P_rᵀ (p, p)."""
        pr = self.directions[:, self.k:]
        return np.asarray(pr @ np.diag(1.0 / self.variances[self.k:]) @ pr.T, dtype=float)


def fit_pca(f_train: FloatArray, k: int) -> PcaModel:
    """PCA of training frequencies ``f_train`` (n, p) [Hz] with ``k`` environmental components."""
    n, p = f_train.shape
    if not 1 <= k < p:
        raise ValueError(f"k = {k}: must be 1..{p - 1} for {p} modes")
    scale = f_train.mean(axis=0)
    x = f_train / scale - 1.0
    x = x - x.mean(axis=0)  # zero up to rounding already; exact centring for the covariance
    lam, vec = np.linalg.eigh(x.T @ x / (n - 1))
    order = np.argsort(lam)[::-1]
    lam, vec = lam[order], vec[:, order]
    # a sign convention, so that a refit on the same data gives the same directions
    vec = vec * np.where(vec[np.argmax(np.abs(vec), axis=0), np.arange(p)] < 0, -1.0, 1.0)
    return PcaModel(scale, vec, np.maximum(lam, np.finfo(float).tiny), k)
