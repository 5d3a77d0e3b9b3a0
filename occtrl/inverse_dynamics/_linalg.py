"""Small dense factorizations through LAPACK directly (numpy's wrappers cost more than the
work on matrices of this size: a complete QR of 38 x 12 is ~15 us in LAPACK, ~60 us in
``numpy.linalg.qr``)."""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack


def complete_qr(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``A = Q R`` for a tall or square (m, k) matrix: Q (m, m) orthogonal and the (k, k)
    block whose upper triangle is R (its strict lower part holds LAPACK's reflectors: read
    it with :func:`solve_upper_transposed` and :func:`triangular_rank_ok`, which ignore it).
    The last m - k columns of Q span the nullspace of Aᵀ."""
    m, k = A.shape
    qr, tau, _, info = lapack.dgeqrf(A)
    if info != 0:
        raise np.linalg.LinAlgError(f"dgeqrf failed ({info})")
    full = np.zeros((m, m), order="F")
    full[:, :k] = qr
    Q, _, info = lapack.dorgqr(full, tau, overwrite_a=True)
    if info != 0:
        raise np.linalg.LinAlgError(f"dorgqr failed ({info})")
    return Q, qr[:k]


def solve_upper_transposed(R: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``R⁻ᵀ B`` for the upper triangle of R (k, k) and B (k,) or (k, p)."""
    X, info = lapack.dtrtrs(R, B, lower=0, trans=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"singular triangular factor (dtrtrs {info})")
    return X


def triangular_rank_ok(R: np.ndarray, rtol: float = 1e-10) -> bool:
    """True when the diagonal of a QR factor shows full rank (``|r_ii| > rtol max |r_jj|``)."""
    d = np.abs(R.diagonal())
    return bool(d.size == 0 or d.min() > rtol * max(d.max(), 1e-300))


def independent_rows(P: np.ndarray, rows: np.ndarray, rtol: float = 1e-9) -> np.ndarray:
    """Indices of a subset of ``rows`` (k, n) linearly independent of each other and of the
    rows of P (m, n) (column-pivoted QR of the rows projected on P's nullspace)."""
    if not rows.shape[0] or (P.shape[0] >= rows.shape[1]):
        return np.zeros(0, dtype=int)
    R = rows
    if P.shape[0]:
        qr, tau, _, info = lapack.dgeqrf(P.T)  # (n, m): P's row space
        Qt, _, info = lapack.dormqr("L", "T", qr, tau, R.T.copy(order="F"), max(1, R.shape[0]))
        R = Qt[P.shape[0] :].T  # the rows' components off P's row space (orthonormal coordinates)
    qr, jpvt, _, _, info = lapack.dgeqp3(np.asfortranarray(R.T))
    d = np.abs(qr.diagonal())
    if not d.size or d[0] <= 0:
        return np.zeros(0, dtype=int)
    rank = int(np.sum(d > rtol * max(d[0], 1.0)))
    return np.sort(jpvt[:rank] - 1)  # (LAPACK's pivots are 1-based)


def equality_qp(H: np.ndarray, g: np.ndarray, P: np.ndarray, r: np.ndarray, rtol: float = 1e-9) -> tuple[np.ndarray, np.ndarray] | None:
    """``min 1/2 x'Hx - g'x  s.t.  P x = r`` (H symmetric positive definite) by the
    nullspace method: with ``Pᵀ = Q R``, ``x = Q_1 R⁻ᵀ r + Q_2 w`` and
    ``(Q_2ᵀ H Q_2) w = Q_2ᵀ (g - H Q_1 R⁻ᵀ r)``; the multipliers solve ``R λ = Q_1ᵀ (g - H x)``
    (``H x - g + Pᵀ λ = 0``). The reduced Hessian keeps the conditioning of the problem
    however few rows a level has (a range-space method's ``P H⁻¹ Pᵀ`` squares a small
    damping's). Returns (x, λ), or None when P is rank deficient (``|r_ii| <= rtol max``).
    """
    n, m = H.shape[0], P.shape[0]
    if not m:
        c, info = lapack.dpotrf(H)
        return (lapack.dpotrs(c, g)[0], np.zeros(0)) if info == 0 else None
    if m > n:
        return None
    Q, R = complete_qr(P.T)
    if not triangular_rank_ok(R, rtol):
        return None
    x = Q[:, :m] @ solve_upper_transposed(R, r)
    if m < n:
        Z = Q[:, m:]
        c, info = lapack.dpotrf(Z.T @ H @ Z)
        if info != 0:
            return None
        x += Z @ lapack.dpotrs(c, Z.T @ (g - H @ x))[0]
    lam, info = lapack.dtrtrs(R, Q[:, :m].T @ (g - H @ x), lower=0)
    return (x, lam) if np.isfinite(x).all() else None
