"""Soft priorities: one weighted least-squares QP over all levels (Fig. 16)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .level_rows import LevelRows
from .qp_backend import QPBackend


def solve_weighted(
    levels: Sequence[LevelRows],
    level_weights: Sequence[float],
    lower: np.ndarray,
    upper: np.ndarray,
    backend: QPBackend,
    damping: float,
    metric: np.ndarray,
) -> tuple[np.ndarray, bool]:
    """``min sum_k w_k (||A_k dq - b_k||^2 + ||s_k||^2) + damping ||dq||^2_M``
    s.t. ``G_k dq - s_k <= h_k`` and ``lower <= dq <= upper``.

    Task-space weights (Fig. 16 bottom, eq. 5) are the task weights inside ``A_k, b_k``
    times ``w_k``; the joint-space weight W^q (Fig. 16 middle, eq. 6) enters as the metric
    M = W^q^-1 of the damping term (for an equality-only, reachable problem and small damping
    this gives dq = W^q J^T (J W^q J^T)^-1 dx). Inequality tasks are soft (slack s_k, weight w_k).

    Returns:
        dq (nv,) and the solver's ok flag.
    """
    nv = lower.shape[0]
    mi = sum(lv.n_in for lv in levels)
    n = nv + mi
    H = np.zeros((n, n))
    H[:nv, :nv] = damping * metric
    g = np.zeros(n)
    C = np.zeros((mi, n))
    u = np.zeros(mi)
    r = 0
    for w, lv in zip(level_weights, levels):
        H[:nv, :nv] += w * (lv.A.T @ lv.A + lv.damping * metric)
        g[:nv] -= w * (lv.A.T @ lv.b)
        m = lv.n_in
        C[r : r + m, :nv] = lv.G
        C[r : r + m, nv + r : nv + r + m] = -np.eye(m)
        H[nv + r : nv + r + m, nv + r : nv + r + m] = w * np.eye(m)
        u[r : r + m] = lv.h
        r += m
    lb = np.concatenate([lower, np.full(mi, -np.inf)])
    ub = np.concatenate([upper, np.full(mi, np.inf)])
    x = backend.solve(H, g, np.zeros((0, n)), np.zeros(0), C, u, lb, ub)
    ok = backend.ok and bool(np.all(np.isfinite(x)))
    return (x[:nv] if ok else np.zeros(nv)), ok
