"""The strict hierarchy in closed form when its higher levels are achievable: one
equality-constrained least squares under a small active set of inequality rows."""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from ..qp.hard_constraints import HardConstraints
from ..qp.hierarchy import HierarchyResult
from ..qp.level_rows import LevelRows
from ._linalg import equality_qp, independent_rows

#: changes of the working set tried before handing the step to the QPs
MAX_CHANGES = 12


def _rows(hard: HardConstraints, levels: Sequence[LevelRows]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every inequality of the hierarchy as ``l <= G x <= u``: hard two-sided rows, bounds
    (unit rows, finite ones only), the levels' rows ``G x <= h`` (the hard rows themselves,
    no copy, when there is nothing else)."""
    n = hard.n
    finite = np.flatnonzero(np.isfinite(hard.lb) | np.isfinite(hard.ub))
    if not finite.size and not any(lv.n_in for lv in levels):
        return hard.C, hard.l, hard.u
    G = [hard.C, np.eye(n)[finite]] + [lv.G for lv in levels]
    lo = [hard.l, hard.lb[finite]] + [np.full(lv.n_in, -np.inf) for lv in levels]
    up = [hard.u, hard.ub[finite]] + [lv.h for lv in levels]
    return np.vstack(G), np.concatenate(lo), np.concatenate(up)


def solve_pinned_closed_form(levels: Sequence[LevelRows], hard: HardConstraints, damping: float, metric: np.ndarray, tol: float = 1e-9,
                             working_set: dict[int, int] | None = None) -> tuple[HierarchyResult | None, dict[int, int]]:  # fmt: skip
    """The pinned route of :func:`occtrl.qp.solve_hierarchy` without a QP solver, or None.

    Every higher level's equality rows and the hard equalities are pinned (``P x = r``),
    and the last level's cost ``1/2 ||A_L x - b_L||² + 1/2 (mu + mu_L) ||x||²_M`` is
    minimised under them and under the inequalities (hard rows, bounds, the levels'
    ``G x <= h``) by an active set whose equality-constrained solves are closed forms
    (``equality_qp``, the nullspace method, with ``H = A_Lᵀ A_L + mu M`` positive definite
    and the working rows ``W`` at their bounds). The violated rows join W (those
    independent of it); when none is violated, the working row whose multiplier has the
    most wrong sign leaves it. When it ends with every row satisfied and every multiplier of
    the right sign, each higher level is at residual zero (its optimum) and the last level
    is optimal: the exact strict (lexicographic) optimum. Otherwise (dependent
    pinned rows: a higher level that cannot be achieved; more than :data:`MAX_CHANGES`
    changes) it returns None and the caller solves the QPs.

    Args:
        levels: the hierarchy (highest first); the last one's rows are the cost.
        hard: hard constraints.
        damping: mu, as :func:`~occtrl.qp.solve_hierarchy`.
        metric: (n, n) positive definite metric of the damping.
        tol: allowed violation (row units, relative to ``1 + |bound|``).
        working_set: rows (index in the stacked inequalities: hard rows, finite bounds, the
            levels' rows) active at the start, +1 upper / -1 lower (the previous step's).

    Returns:
        the result (route ``"closed_form"``) or None, and the final working set.
    """
    t0 = time.perf_counter()
    last = levels[-1]
    H = last.A.T @ last.A
    H += (damping + last.damping) * metric
    P0 = np.vstack([hard.A] + [lv.A for lv in levels[:-1]])
    r0 = np.concatenate([hard.b] + [lv.b for lv in levels[:-1]])
    G, lo, up = _rows(hard, levels)
    eq = np.flatnonzero(lo == up)  # two-sided rows with l = u: equalities
    W = {i: s for i, s in (working_set or {}).items() if i < G.shape[0] and i not in eq}
    g = last.A.T @ last.b
    scale_u = np.abs(up)
    scale_u += 1.0
    scale_u *= tol
    scale_l = np.abs(lo)
    scale_l += 1.0
    scale_l *= tol
    m0 = P0.shape[0] + eq.size
    for _ in range(MAX_CHANGES + 1):
        idx = np.fromiter(W, dtype=int, count=len(W))
        P = np.vstack([P0, G[eq], G[idx]])
        r = np.concatenate([r0, up[eq], np.where(np.fromiter(W.values(), dtype=float, count=len(W)) > 0, up[idx], lo[idx])])
        sol = equality_qp(H, g, P, r)
        if sol is None:
            return None, {}
        x, lam = sol
        Gx = G @ x
        viol = np.maximum(Gx - up - scale_u, lo - Gx - scale_l)
        viol[eq] = -np.inf
        viol[idx] = -np.inf
        bad = np.flatnonzero(viol > 0)
        if bad.size:  # the violated rows join (those independent of the working rows)
            for i in bad[independent_rows(P, G[bad])]:
                W[int(i)] = 1 if Gx[i] > up[i] else -1
            continue
        mult = lam[m0:] * np.fromiter(W.values(), dtype=float, count=len(W))  # >= 0 when right
        if mult.size and mult.min() < -1e-10 * (1.0 + np.abs(lam).max()):
            del W[int(idx[int(np.argmin(mult))])]
            continue
        x.flags.writeable = False
        k = len(levels)
        res = HierarchyResult(x, tuple(lv.residual(x) for lv in levels), (False,) * k, "solved", "closed_form", 0, time.perf_counter() - t0)
        return res, W
    return None, {}

