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


def _solve_pinned(
    levels: Sequence[LevelRows],
    lower: np.ndarray,
    upper: np.ndarray,
    backend: QPBackend,
    damping: float,
    metric: np.ndarray,
    buffers: list,
) -> np.ndarray | None:
    """The last level's QP with every higher level's rows as hard constraints
    (``A_i dq = b_i``, ``G_i dq <= h_i``), or None when that is infeasible.

    When it is feasible every higher level reaches residual 0, the best it could, so this
    single QP is the strict answer (one solve instead of one per level).
    """
    nv = lower.shape[0]
    hi_levels, last = levels[:-1], levels[-1]
    me = sum(lv.n_eq for lv in hi_levels)
    m_hi = sum(lv.n_in for lv in hi_levels)
    mi = last.n_in
    buf = buffers[0] if buffers else None
    if buf is None or buf.key != (nv, me, m_hi, mi):
        buf = _Buffers(nv, me, m_hi, mi)
        buffers[:] = [buf]
    np.matmul(last.A.T, last.A, out=buf.H[:nv, :nv])
    buf.H[:nv, :nv] += (damping + last.damping) * metric
    np.matmul(last.A.T, last.b, out=buf.g[:nv])
    np.negative(buf.g[:nv], out=buf.g[:nv])
    re = ri = 0
    for lv in hi_levels:
        buf.A[re : re + lv.n_eq, :nv] = lv.A
        buf.b[re : re + lv.n_eq] = lv.b
        re += lv.n_eq
        buf.C[ri : ri + lv.n_in, :nv] = lv.G
        buf.u[ri : ri + lv.n_in] = lv.h
        ri += lv.n_in
    buf.C[m_hi:, :nv] = last.G
    buf.u[m_hi:] = last.h
    buf.lb[:nv] = lower
    buf.ub[:nv] = upper
    x = backend.solve(buf.H, buf.g, buf.A, buf.b, buf.C, buf.u, buf.lb, buf.ub)
    if not (backend.ok and np.isfinite(x).all()):
        return None
    dq = np.clip(x[:nv], lower, upper)
    # the pins must hold: a backend's "solved" within its tolerance, checked here
    if re and np.abs(buf.A[:, :nv] @ dq - buf.b).max() > 1e-7:
        return None
    if m_hi and (buf.C[:m_hi, :nv] @ dq - buf.u[:m_hi]).max() > 1e-7:
        return None
    return dq


def solve_strict(
    levels: Sequence[LevelRows],
    lower: np.ndarray,
    upper: np.ndarray,
    backends: Sequence[QPBackend],
    damping: float,
    metric: np.ndarray,
    slack_tol: float = 1e-7,
    buffers: list | None = None,
    pinned: tuple[QPBackend, list] | None = None,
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
        pinned: optional (backend, buffer list) for a first try with every higher level pinned
            to residual 0 in the last level's QP (:func:`_solve_pinned`): one QP per step while
            the higher levels are feasible, the cascade otherwise.

    Returns:
        dq (nv,), residual of each level, relaxed flag of each level, solver ok.
    """
    nv = lower.shape[0]
    if buffers is None:
        buffers = []
    if pinned is not None and len(levels) > 1:
        dq = _solve_pinned(levels, lower, upper, pinned[0], damping, metric, pinned[1])
        if dq is not None:
            w = [np.maximum(lv.G @ dq - lv.h, 0.0) for lv in levels]
            return dq, [lv.residual(dq) for lv in levels], [bool(v.max(initial=0.0) > slack_tol) for v in w], True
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
            # all pinned rows at the latest answer: exactly consistent (each level moves the
            # earlier pins by its solver tolerance only, and active-set solvers reject pins
            # that are inconsistent by 1e-10 when bounds are active)
            np.matmul(buf.A[:, :nv], dq, out=buf.b)
            np.maximum(buf.u[:m_hi], buf.C[:m_hi, :nv] @ dq, out=buf.u[:m_hi])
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


def solve_strict_unconstrained(
    levels: Sequence[LevelRows],
    lower: np.ndarray,
    upper: np.ndarray,
    damping: float,
    metric: np.ndarray,
    tol: float = 1e-9,
    rank_tol: float = 1e-9,
) -> tuple[np.ndarray, list[float]] | None:
    """The strict cascade's answer when no bound or inequality is active, or None.

    Solves the same damped level problems as :func:`solve_strict` without the bounds and
    inequality rows, by nested nullspace bases (dq = dq_{k-1} + Z_k z, Z_k an orthonormal
    basis of the nullspace of the higher levels' rows, eq. 71): level k minimises
    ``||A_k dq - b_k||^2 + mu_k ||dq||^2_M`` over z in closed form. If the result satisfies
    every bound and inequality it is also the constrained lexicographic optimum (the
    optimum of a relaxation that is feasible), so the QPs can be skipped; otherwise None.
    """
    nv = lower.shape[0]
    dq = np.zeros(nv)
    Z = np.eye(nv)
    residuals = []
    for lv in levels:
        if lv.n_eq and Z.shape[1]:
            M = lv.A @ Z
            r = lv.b - lv.A @ dq
            mu = damping + lv.damping
            ZM = Z.T @ metric
            K = M.T @ M + mu * (ZM @ Z)
            z = np.linalg.solve(K, M.T @ r - mu * (ZM @ dq))
            dq = dq + Z @ z
            _, s, Vt = np.linalg.svd(M, full_matrices=True)
            rank = int(np.sum(s > rank_tol * max(1.0, s.max(initial=0.0))))
            Z = Z @ Vt[rank:].T
        residuals.append(lv.residual(dq))
    if np.any(dq < lower - tol) or np.any(dq > upper + tol):
        return None
    for lv in levels:
        if lv.n_in and np.any(lv.G @ dq > lv.h + tol):
            return None
    return dq, residuals
