"""Soft priorities: one weighted least-squares QP over all levels (Fig. 16)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ...qp.hard_constraints import HardConstraints
from ...qp.hierarchy import HierarchyWorkspace
from ...qp.level_rows import LevelRows


def solve_weighted(
    levels: Sequence[LevelRows],
    level_weights: Sequence[float],
    hard: HardConstraints,
    workspace: HierarchyWorkspace,
    damping: float,
    metric: np.ndarray,
) -> tuple[np.ndarray, bool]:
    """``min sum_k w_k (||A_k dq - b_k||^2 + ||s_k||^2) + damping ||dq||^2_M``
    s.t. ``G_k dq - s_k <= h_k`` and the hard constraints (joint limits).

    Task-space weights (Fig. 16 bottom, eq. 5) are the task weights inside ``A_k, b_k``
    times ``w_k``; the joint-space weight W^q (Fig. 16 middle, eq. 6) enters as the metric
    M = W^q^-1 of the damping term (for an equality-only, reachable problem and small damping
    this gives dq = W^q J^T (J W^q J^T)^-1 dx). Inequality tasks are soft (slack s_k, weight w_k).

    Args:
        levels: rows of each level.
        level_weights: w_k per level.
        hard: constraints that hold (bounds on dq, hard rows).
        workspace: persistent solver and buffers (kept between calls).
        damping, metric: Tikhonov weight and its (nv, nv) metric.

    Returns:
        dq (nv,) and True when the solver's answer was usable (else zeros).
    """
    nv = hard.n
    mi = sum(lv.n_in for lv in levels)
    qp = workspace.level(("weighted",), nv, mi, hard.n_eq, hard.n_in + mi)
    H, g = qp.H, qp.g
    H[:nv, :nv] = damping * metric
    g[:nv] = 0.0
    qp.A[:, :nv], qp.b[:] = hard.A, hard.b
    qp.C[: hard.n_in, :nv], qp.l[: hard.n_in], qp.u[: hard.n_in] = hard.C, hard.l, hard.u
    qp.lb[:nv], qp.ub[:nv] = hard.lb, hard.ub
    r, s = hard.n_in, nv
    for w, lv in zip(level_weights, levels):
        H[:nv, :nv] += w * (lv.A.T @ lv.A + lv.damping * metric)
        g[:nv] -= w * (lv.A.T @ lv.b)
        m = lv.n_in
        qp.C[r : r + m, :nv] = lv.G
        qp.u[r : r + m] = lv.h
        H[s : s + m, s : s + m] = w * np.eye(m)
        r += m
        s += m
    res = qp.solve(workspace)
    return (np.array(res.x[:nv]) if res.usable else np.zeros(nv)), res.usable
