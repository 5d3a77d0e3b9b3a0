"""The strict hierarchy below a QP-solved top level by a primal active set: every lower
level starts where the higher levels left the point, so it stays feasible by construction.

The rescue of a cascade whose lower level a dual active set declared infeasible (pins at a
degenerate vertex); measured 2.4x slower than the QP cascade on pushed Talos states even
with the relaxed levels by QPs (scripts/bench_wbc.py: its active set is Python, DAQP's is
C), so not the first route."""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from ..qp.hard_constraints import HardConstraints
from ..qp.hierarchy import HierarchyResult, HierarchyWorkspace, solve_hierarchy
from ..qp.level_rows import LevelRows
from ._linalg import equality_qp, independent_rows
from .pinned_closed_form import _rows

#: changes of a level's working set before the level is handed to the QPs
MAX_CHANGES = 40
#: a step shorter than this (relative to |x|) is no step
STEP_TOL = 1e-12


def _level(H: np.ndarray, g: np.ndarray, P: np.ndarray, G: np.ndarray, lo: np.ndarray, up: np.ndarray, x: np.ndarray,
           tol: float) -> np.ndarray | None:  # fmt: skip
    """``min 1/2 x'Hx - g'x`` s.t. ``P x = P x_0`` and ``lo <= G x <= up`` from a feasible
    x_0 (Nocedal & Wright, Numerical Optimization, Algorithm 16.3), or None."""
    x = x.copy()
    scale_u = tol * (1.0 + np.abs(up))
    scale_l = tol * (1.0 + np.abs(lo))
    with np.errstate(invalid="ignore"):
        fixed = np.isfinite(lo) & np.isfinite(up) & (up - lo <= scale_u + scale_l)  # rows pinned to one value (a braking joint)
        Gx = G @ x
        at_up, at_lo = Gx >= up - scale_u, Gx <= lo + scale_l
    eq = np.flatnonzero(fixed)
    if eq.size:
        P = np.vstack([P, G[eq]])
        P = P[independent_rows(np.zeros((0, P.shape[1])), P)]
    cand = np.flatnonzero((at_up | at_lo) & ~fixed)
    keep = cand[independent_rows(P, G[cand])]
    W = {int(i): (1.0 if at_up[i] else -1.0) for i in keep}
    m0 = P.shape[0]
    row_norms = np.sqrt(np.einsum("ij,ij->i", G, G))
    for _ in range(MAX_CHANGES):
        idx = np.fromiter(W, dtype=int, count=len(W))
        Pw = np.vstack([P, G[idx]])
        step = equality_qp(H, g - H @ x, Pw, np.zeros(Pw.shape[0]))  # the step p from x
        if step is None:
            return None
        p, lam = step
        if np.abs(p).max() <= STEP_TOL * (1.0 + np.abs(x).max()):
            sign = np.fromiter(W.values(), dtype=float, count=len(W))
            mult = lam[m0:] * sign  # >= 0: the row pushes the right way
            if not mult.size or mult.min() >= -1e-10 * (1.0 + np.abs(lam).max(initial=0.0)):
                return x
            del W[int(idx[int(np.argmin(mult))])]
            continue
        Gp = G @ p
        Gx = G @ x
        eps = 1e-10 * np.abs(p).max() * row_norms  # rows along which p does not move are no block
        with np.errstate(divide="ignore", invalid="ignore"):
            a_up = np.where(Gp > eps, (up - Gx) / Gp, np.inf)
            a_lo = np.where(Gp < -eps, (lo - Gx) / Gp, np.inf)
        a_up[idx], a_lo[idx] = np.inf, np.inf
        a_up[eq], a_lo[eq] = np.inf, np.inf
        a_up, a_lo = np.maximum(np.nan_to_num(a_up, nan=np.inf), 0.0), np.maximum(np.nan_to_num(a_lo, nan=np.inf), 0.0)
        iu, il = int(np.argmin(a_up)), int(np.argmin(a_lo))
        alpha = min(1.0, a_up[iu], a_lo[il])
        x += alpha * p
        if alpha < 1.0:
            W[iu if a_up[iu] <= a_lo[il] else il] = 1.0 if a_up[iu] <= a_lo[il] else -1.0
    return None


def solve_primal_cascade(levels: Sequence[LevelRows], hard: HardConstraints, workspace: HierarchyWorkspace, damping: float,
                         metric: np.ndarray, tol: float = 1e-9, split: int = 1) -> HierarchyResult | None:  # fmt: skip
    """Levels ``[0, split)`` by the QPs of :func:`occtrl.qp.solve_hierarchy`, each lower
    level by a primal active set from the point the levels above reached, or None.

    Level k minimises ``1/2 ||A_k x - b_k||² + 1/2 (mu + mu_k) ||x||²_M`` with every higher
    level's rows pinned at their values there (each one's optimum, unique in its rows) and
    every inequality of the hierarchy hard. A primal active set keeps the point feasible
    throughout (its start is the higher levels' answer, its working set a linearly
    independent subset of the rows active there), so degenerate pins (a relaxed level's
    optimum at a vertex of the cones, where a dual active set may declare the next level
    infeasible) cost nothing. None when a level needs more than :data:`MAX_CHANGES` changes
    of its working set or level 0's QP fails; the caller then solves every level by QPs.

    Args:
        levels: the hierarchy (highest first; inequality rows only in the top levels, which
            the lower levels then keep at the slack reached).
        hard: hard constraints (no equalities: the nullspace formulation's).
        workspace: level 0's persistent QP solver.
        damping, metric: as :func:`occtrl.qp.solve_hierarchy`.
        tol: rows within ``tol (1 + |bound|)`` of a bound are active.
        split: the number of top levels solved by QPs (1 <= split < len(levels); the
            relaxed ones: the primal active set pays for every row it meets on its way).
    """
    t0 = time.perf_counter()
    if hard.n_eq or any(lv.n_in for lv in levels[split:]):
        return None
    top = solve_hierarchy(levels[:split], hard, workspace, damping, metric)
    if not top.ok:
        return None
    x = np.array(top.x)
    G, lo, up = _rows(hard, ())
    for lv in levels[:split]:  # the top levels' inequalities keep the slack they reached
        if lv.n_in:
            G, lo, up = np.vstack([G, lv.G]), np.r_[lo, np.full(lv.n_in, -np.inf)], np.r_[up, np.maximum(lv.h, lv.G @ x)]
    pins = [lv.A for lv in levels[:split]]
    for lv in levels[split:]:
        H = lv.A.T @ lv.A
        H += (damping + lv.damping) * metric
        P = np.vstack(pins)
        P = P[independent_rows(np.zeros((0, P.shape[1])), P)]  # (pinned at their values: dependent rows hold anyway)
        x = _level(H, lv.A.T @ lv.b, P, G, lo, up, x, tol)
        if x is None:
            return None
        pins.append(lv.A)
    x.flags.writeable = False
    k = len(levels)
    return HierarchyResult(x, tuple(lv.residual(x) for lv in levels), (False,) * k, "solved", "primal_cascade", top.iterations,
                           time.perf_counter() - t0)  # fmt: skip
