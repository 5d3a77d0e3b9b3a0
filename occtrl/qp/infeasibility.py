"""A Farkas certificate of primal infeasibility, built from a solver's last iterate.

A solver stopped by its bounds (ProxQP, which on infeasible QPs runs to ``max_iter``
without recognising them) leaves an iterate x̄ near the point of least (weighted) violation.
The rows it violates, each signed ``s_i`` towards its violated bound ``β_i``, give the
certificate: nonnegative weights λ (sum 1) with ``c = Σ λ_i s_i m_i ≈ 0`` and
``σ = Σ λ_i s_i β_i < 0``. Every feasible x has ``s_i m_i x <= s_i β_i``, so
``c'x <= σ``, i.e. ``||x|| >= -σ / ||c||``: no feasible point lies within that radius
(Boyd & Vandenberghe, Convex Optimization, sec. 5.8.1, the alternative of a system of
inequalities). The weights are the nonnegative least squares of ``c``.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.optimize import nnls

#: a certificate counts when it excludes every point within this many times 1 + ||x̄||_∞
RADIUS_FACTOR = 1e4


def _rows(M) -> np.ndarray:
    return M.toarray() if sp.issparse(M) else np.asarray(M, dtype=float)


def infeasibility_radius(x: np.ndarray, A, b, C, l, u, lb, ub, tol: float = 1e-7) -> float:
    """Radius within which the rows ``A x = b, l <= C x <= u, lb <= x <= ub`` have no
    solution, proved by the rows that ``x`` (n,) violates by more than ``tol`` (row units);
    0.0 when those rows prove nothing (e.g. x violates nothing).

    Args:
        x: (n,) a solver's last iterate.
        A, b: (me, n) dense or sparse, (me,) equality rows.
        C, l, u: (mi, n) dense or sparse, (mi,), (mi,) two-sided rows (``±inf`` allowed).
        lb, ub: (n,) bounds of x (``±inf`` allowed).
        tol: a row counts as violated beyond this.

    Returns:
        ``-σ / ||c||`` (inf when c = 0 exactly), or 0.0.
    """
    x = np.asarray(x, dtype=float)
    if not np.all(np.isfinite(x)):
        return 0.0
    n = x.shape[0]
    R, beta = [], []
    if A.shape[0]:
        r = A @ x - b
        for sign in (1.0, -1.0):
            i = np.flatnonzero(sign * r > tol)
            R.append(sign * _rows(A[i]))
            beta.append(sign * b[i])
    if C.shape[0]:
        Cx = C @ x
        i, k = np.flatnonzero(Cx > u + tol), np.flatnonzero(Cx < l - tol)
        R += [_rows(C[i]), -_rows(C[k])]
        beta += [u[i], -l[k]]
    eye = np.eye(n)
    i, k = np.flatnonzero(x > ub + tol), np.flatnonzero(x < lb - tol)
    R += [eye[i], -eye[k]]
    beta += [ub[i], -lb[k]]
    R, beta = np.vstack(R), np.concatenate(beta)
    if not R.shape[0]:
        return 0.0
    scale = np.linalg.norm(R, axis=1)  # unit rows: the weights do not favour long ones
    R, beta = R / scale[:, None], beta / scale
    w = 1e3  # the weight of sum(λ) = 1 against c = 0
    lam, _ = nnls(np.vstack([R.T, np.full((1, R.shape[0]), w)]), np.r_[np.zeros(n), w])
    c, sigma = R.T @ lam, float(lam @ beta)
    if not sigma < 0.0:
        return 0.0
    nc = float(np.linalg.norm(c))
    return float("inf") if nc == 0.0 else -sigma / nc


def certifies_infeasible(x: np.ndarray, A, b, C, l, u, lb, ub, tol: float = 1e-7) -> bool:
    """True when the rows violated at ``x`` prove that no feasible point lies within
    :data:`RADIUS_FACTOR` ``(1 + ||x||_∞)`` (arguments as :func:`infeasibility_radius`)."""
    size = 1.0 + float(np.abs(x).max(initial=0.0)) if np.all(np.isfinite(x)) else 1.0
    return infeasibility_radius(x, A, b, C, l, u, lb, ub, tol) > RADIUS_FACTOR * size
