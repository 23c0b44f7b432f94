"""Dense symmetric linear algebra on numpy alone.

scipy.linalg costs about 0.4 s to import (more on a busy machine), several times a whole E01
run, so the common path (beam and vehicle models, the fast solver's factorisation) uses
these numpy equivalents; scipy stays for the large or sparse cases that need it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def generalized_eigh(a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Eigenvalues (ascending) and b-normalised vectors of the symmetric-definite problem
    a v = μ b v (b positive definite), by the Cholesky reduction of LAPACK's sygv:
    b = L Lᵀ, C = L⁻¹ a L⁻ᵀ, C w = μ w, v = L⁻ᵀ w;
    raises LinAlgError when b is not positive definite."""
    low = np.linalg.cholesky(b)
    half = np.linalg.solve(low, a)  # L⁻¹ a
    c = np.linalg.solve(low, half.T)  # L⁻¹ (L⁻¹ a)ᵀ = L⁻¹ a L⁻ᵀ (a symmetric)
    mu, w = np.linalg.eigh(0.5 * (c + c.T))
    return mu, np.asarray(np.linalg.solve(low.T, w), dtype=np.float64)
