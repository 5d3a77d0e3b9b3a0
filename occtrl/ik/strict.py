"""Strict (lexicographic) hierarchy as a cascade of QPs, one per level.

Level k solves (Kanoun, Lamiraux & Wieber 2011, "Kinematic control of redundant manipulators:
generalizing the task-priority framework to inequality tasks", IEEE T-RO 27(4)):

    min_{dq, w}  ||A_k dq - b_k||^2 + ||w||^2 + damping ||dq||^2_M
    s.t.         A_i dq = A_i dq_i*            (i < k: what level i achieved)
                 G_i dq <= h_i + w_i*          (i < k: its optimal inequality slack)
                 G_k dq - w <= h_k
                 lower <= dq <= upper          (joint limits, hard at every level)

so a lower level never changes what a higher level achieved; an infeasible level is relaxed
in least squares (its slack w* > 0 is reported) and never produces NaN.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .level_rows import LevelRows
from .qp_backend import QPBackend, make_backend


class _Buffers:
    """Preallocated QP arrays of one level (reallocated only when its sizes change)."""

    def __init__(self, nv: int, me: int, m_hi: int, mi: int) -> None:
        n = nv + mi
        self.key = (nv, me, m_hi, mi)
        self.H = np.zeros((n, n))
        self.H[nv:, nv:] = np.eye(mi)
        self.g = np.zeros(n)
        self.A = np.zeros((me, n))
        self.b = np.zeros(me)
        self.C = np.zeros((m_hi + mi, n))
        self.C[m_hi:, nv:] = -np.eye(mi)
        self.u = np.zeros(m_hi + mi)
        self.lb = np.full(n, -np.inf)
        self.ub = np.full(n, np.inf)


def _solve_frozen(buf: _Buffers, nv: int, dq_prev: np.ndarray, backend: QPBackend, tol: float = 1e-9) -> np.ndarray | None:
    """Level QP again with the bounds active at the previous level frozen and the higher
    levels' equality rows reduced to full row rank.

    An active-set solver fails when the higher levels' pinned rows and the active bounds
    outnumber the joints (a level that was infeasible because of the limits): the frozen
    joints keep what the higher levels achieved, and the row combinations that only involve
    frozen joints hold by construction, so strictness is kept.
    """
    n = buf.H.shape[0]
    at = np.flatnonzero((dq_prev <= buf.lb[:nv] + tol) | (dq_prev >= buf.ub[:nv] - tol))
    keep = np.setdiff1d(np.arange(n), at)
    xB = dq_prev[at]
    H = buf.H[np.ix_(keep, keep)]
    g = buf.g[keep] + buf.H[np.ix_(keep, at)] @ xB
    A = buf.A[:, keep]
    b = buf.b - buf.A[:, at] @ xB
    if A.shape[0]:
        U, sv, _ = np.linalg.svd(A, full_matrices=False)
        r = int(np.sum(sv > 1e-9 * max(1.0, sv.max(initial=0.0))))
        A, b = U[:, :r].T @ A, U[:, :r].T @ b
    C = buf.C[:, keep]
    u = buf.u - buf.C[:, at] @ xB
    z = backend.solve(H, g, A, b, C, u, buf.lb[keep], buf.ub[keep])
    if not (backend.ok and np.isfinite(z).all()):
        return None
    x = np.zeros(n)
    x[keep] = z
    x[at] = xB
    return x


def solve_strict(
    levels: Sequence[LevelRows],
    lower: np.ndarray,
    upper: np.ndarray,
    backends: Sequence[QPBackend],
    damping: float,
    metric: np.ndarray,
    slack_tol: float = 1e-7,
    buffers: list | None = None,
) -> tuple[np.ndarray, list[float], list[bool], bool]:
    """Solve a strict hierarchy.

    Args:
        levels: rows of each level, highest priority first.
        lower, upper: bounds (nv,) on dq.
        backends: one persistent QP backend per level (warm-started, rebuilt only when
            a level's dimensions change).
        damping: Tikhonov weight (units [error]^2 / [tangent]^2) added at every level:
            bounded steps near singular configurations.
        metric: (nv, nv) joint-space metric M of the damping term (inverse of the
            joint-space weight W^q of Fig. 16).
        slack_tol: an inequality slack above this marks the level as relaxed.
        buffers: a list kept by the caller between steps (preallocated arrays per level).

    Returns:
        dq (nv,), residual of each level, relaxed flag of each level, solver ok.
    """
    nv = lower.shape[0]
    if buffers is None:
        buffers = []
    while len(buffers) < len(levels):
        buffers.append(None)
    dq = np.zeros(nv)
    Hq = damping * metric
    residuals: list[float] = []
    relaxed: list[bool] = []
    ok = True
    me = m_hi = 0  # rows of the higher levels' equalities / inequalities
    prev: _Buffers | None = None
    for k, lv in enumerate(levels):
        mi = lv.n_in
        buf = buffers[k]
        if buf is None or buf.key != (nv, me, m_hi, mi):
            buf = buffers[k] = _Buffers(nv, me, m_hi, mi)
        np.matmul(lv.A.T, lv.A, out=buf.H[:nv, :nv])
        buf.H[:nv, :nv] += Hq if lv.damping == 0.0 else (damping + lv.damping) * metric
        np.matmul(lv.A.T, lv.b, out=buf.g[:nv])
        np.negative(buf.g[:nv], out=buf.g[:nv])
        if prev is not None:  # higher levels' rows: those of level k-1 plus level k-1 itself
            pme, pmh = prev.A.shape[0], prev.C.shape[0] - levels[k - 1].n_in
            buf.A[:pme, :nv] = prev.A[:, :nv]
            buf.b[:pme] = prev.b
            buf.C[:pmh, :nv] = prev.C[:pmh, :nv]
            buf.u[:pmh] = prev.u[:pmh]
            lp = levels[k - 1]
            buf.A[pme:, :nv] = lp.A
            buf.b[pme:] = lp.A @ dq
            buf.C[pmh:m_hi, :nv] = lp.G
            buf.u[pmh:m_hi] = lp.h + w
        buf.C[m_hi:, :nv] = lv.G
        buf.u[m_hi:] = lv.h
        buf.lb[:nv] = lower
        buf.ub[:nv] = upper
        x = backends[k].solve(buf.H, buf.g, buf.A, buf.b, buf.C, buf.u, buf.lb, buf.ub)
        if not (backends[k].ok and np.isfinite(x).all()):
            # degenerate level (too many pinned rows + active bounds): frozen retry
            x = _solve_frozen(buf, nv, dq, make_backend(backends[k].name)) if k else None
            if x is None:  # never pass NaN down: keep what the higher levels achieved
                ok = False
                x = np.concatenate([dq, np.zeros(mi)])
        # pin the next levels to a point exactly within the bounds (solver tolerance may
        # leave it 1e-9 outside, which ALM/ADMM solvers then report as infeasible)
        dq = np.clip(x[:nv], lower, upper)
        w = np.maximum(lv.G @ dq - lv.h, 0.0)
        residuals.append(lv.residual(dq))
        relaxed.append(bool(w.max(initial=0.0) > slack_tol))
        me += lv.n_eq
        m_hi += mi
        prev = buf
    return dq, residuals, relaxed, ok
