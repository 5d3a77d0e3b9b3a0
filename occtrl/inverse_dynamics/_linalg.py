"""Small dense factorizations through LAPACK directly (numpy's wrappers cost more than the
work on matrices of this size: a complete QR of 38 x 12 is ~15 us in LAPACK, ~60 us in
``numpy.linalg.qr``)."""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack


def complete_qr(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``A = Q R`` for a tall or square (m, k) matrix: Q (m, m) orthogonal, R (k, k) upper
    triangular (the top of the full R). The last m - k columns of Q span the nullspace of Aᵀ."""
    m, k = A.shape
    qr, tau, _, info = lapack.dgeqrf(A)
    if info != 0:
        raise np.linalg.LinAlgError(f"dgeqrf failed ({info})")
    R = np.triu(qr[:k])
    full = np.zeros((m, m), order="F")
    full[:, :k] = qr
    Q, _, info = lapack.dorgqr(full, tau, overwrite_a=True)
    if info != 0:
        raise np.linalg.LinAlgError(f"dorgqr failed ({info})")
    return Q, R


def solve_upper_transposed(R: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``R⁻ᵀ B`` for an upper-triangular R (k, k) and B (k,) or (k, p)."""
    X, info = lapack.dtrtrs(R, B, lower=0, trans=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"singular triangular factor (dtrtrs {info})")
    return X


def triangular_rank_ok(R: np.ndarray, rtol: float = 1e-10) -> bool:
    """True when the diagonal of a QR factor shows full rank (``|r_ii| > rtol max |r_jj|``)."""
    d = np.abs(np.diag(R))
    return bool(d.size == 0 or d.min() > rtol * max(d.max(), 1e-300))
