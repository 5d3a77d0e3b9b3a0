"""A cascade level's QP on the face of the higher levels' optimal set (the carried active set).

At a degenerate vertex (pinned rows plus active hard rows outnumber the free directions:
measured on pushed Talos steps, 9 pins and 26-30 active rows of 98 on 32 variables) a dual
active set declares a lower level infeasible although the higher level's answer x̄ is a
feasible point of it. The rows a higher level held with a positive multiplier are active at
every point of its optimal set (complementary slackness holds between every primal and
every dual optimum of a convex QP), so they are equalities for every lower level: with the
pinned rows, ``E x = E x̄``. Solving on ``x = x̄ + N z`` (N an orthonormal basis of E's
nullspace) drops them and every row constant on the face, leaves ``z = 0`` feasible, and
keeps the level strict: every point of the face keeps what the higher levels achieved
(the carried active set of Escande, Mansard & Wieber 2014, "Hierarchical quadratic
programming: fast online humanoid-robot motion generation", IJRR 33(7)).
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from .problem import QPProblem
from .registry import make_solver
from .result import QPResult


class SolverSettings(Protocol):
    """What the reduced QPs are solved with (a :class:`~occtrl.qp.HierarchyWorkspace`)."""

    solver: str
    options: dict[str, Any]
    max_iter: int | None
    time_limit: float

#: DAQP's proximal-point iterations on the reduced QP: its Hessian has curvature only from the
#: damping (1e-9-1e-6) in the directions the level's rows leave free, and the dual active set
#: then declares such QPs infeasible (measured: 16 of 600 degenerate constructed cases
#: without, 0 with); the iterations converge to the same optimum
PROXIMAL = {"eps_prox": 1e-6}
#: a row whose coefficients on the face are below this (unit rows) is constant on it
CONSTANT_ROW = 1e-9


def strong_rows(z: np.ndarray, damping: float, x: np.ndarray) -> np.ndarray:
    """Rows whose multiplier is clearly positive (bool, z's shape): above ``1e-6`` of the
    largest and above what the damping alone could give a row, ``10 mu (1 + |x|_∞)``."""
    za = np.abs(z)
    scale = 1.0 + float(za.max(initial=0.0))
    return za > max(1e-6 * scale, 10.0 * damping * (1.0 + float(np.abs(x).max(initial=0.0))))


def _nullspace(E: np.ndarray, nx: int) -> np.ndarray:
    if not E.shape[0]:
        return np.eye(nx)
    _, s, Vt = np.linalg.svd(E, full_matrices=True)
    rank = int(np.sum(s > 1e-9 * max(1.0, s.max(initial=0.0))))
    return Vt[rank:].T


def solve_proximal(problem: QPProblem, ws: SolverSettings) -> QPResult:
    """``problem`` solved cold by the workspace's solver, DAQP with :data:`PROXIMAL`."""
    options = {**PROXIMAL, **ws.options} if ws.solver == "daqp" else ws.options
    return make_solver(ws.solver, problem, warm_start=False, max_iter=ws.max_iter, time_limit=ws.time_limit, options=options).solve()


def solve_on_active_face(problem: QPProblem, x_bar: np.ndarray, strong_c: np.ndarray, strong_b: np.ndarray,
                         ws: SolverSettings) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:  # fmt: skip
    """A level's QP restricted to the face through ``x_bar`` where the equality rows, the
    rows ``strong_c`` and the bounds ``strong_b`` keep their values at ``x_bar``.

    Args:
        problem: the level's QP (dense; nx variables, me equalities, mi rows), for which
            ``x_bar`` is feasible (to round-off: the rows are widened to contain it).
        x_bar: (nx,) the higher levels' answer.
        strong_c: (mi,) bool, rows held active by a higher level.
        strong_b: (nx,) bool, bounds held active (frozen at ``x_bar``).
        ws: the workspace whose solver kind solves the reduced QP.

    Returns:
        x (nx,), the multipliers of the rows (mi,) and of the bounds (nx,) (zero on the
        carried ones), or None when the solver fails on the reduced QP.
    """
    H, g = problem.dense_P(), problem.q
    C, l, u, lb, ub = np.asarray(problem.C), problem.l, problem.u, problem.lb, problem.ub
    nx, mi = H.shape[0], C.shape[0]
    E = np.vstack([np.asarray(problem.A), C[strong_c], np.eye(nx)[strong_b]])
    N = _nullspace(E, nx)
    z_rows, z_box = np.zeros(mi), np.zeros(nx)
    if not N.shape[1]:  # the face is the point x_bar: nothing left to choose
        return x_bar.copy(), z_rows, z_box
    bounded = np.flatnonzero(~strong_b & (np.isfinite(lb) | np.isfinite(ub)))
    M = np.vstack([C @ N, N[bounded]])  # the bounds as rows: x_j = x̄_j + N_j z
    lo = np.r_[l - C @ x_bar, lb[bounded] - x_bar[bounded]]
    hi = np.r_[u - C @ x_bar, ub[bounded] - x_bar[bounded]]
    keep = np.flatnonzero((np.linalg.norm(M, axis=1) > CONSTANT_ROW) & ~np.r_[strong_c, np.zeros(bounded.size, bool)])
    sub = QPProblem(N.T @ H @ N, N.T @ (g + H @ x_bar), C=M[keep], l=np.minimum(lo[keep], 0.0), u=np.maximum(hi[keep], 0.0))
    res = solve_proximal(sub, ws)
    if not res.usable:
        return None
    z_all = np.zeros(mi + bounded.size)
    z_all[keep] = res.z
    z_rows[:] = z_all[:mi]
    z_box[bounded] = z_all[mi:]
    return x_bar + N @ res.x, z_rows, z_box
