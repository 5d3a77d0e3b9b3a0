"""Strict (lexicographic) hierarchies of QPs under constraints that hold at every level.

Level k solves (Kanoun, Lamiraux & Wieber 2011, "Kinematic control of redundant manipulators:
generalizing the task-priority framework to inequality tasks", IEEE T-RO 27(4)):

    min_{x, w}  1/2 ||A_k x - b_k||^2 + 1/2 ||w||^2 + 1/2 (mu + mu_k) ||x||^2_M
    s.t.        hard constraints (A_h x = b_h, l_h <= C_h x <= u_h, lb <= x <= ub)
                A_i x = A_i x_i*            (i < k: what level i achieved)
                G_i x <= h_i + w_i*         (i < k: its optimal inequality slack)
                G_k x - w <= h_k

so a lower level never changes what a higher level achieved, and an infeasible level is
relaxed in least squares (its slack w* > 0 is reported) and never produces NaN.

Routes: :func:`solve_hierarchy` first tries the last level's QP with every higher level's
rows hard (one QP: when it is feasible every higher level reaches residual 0, its best), then
the cascade of one QP per level; :func:`solve_hierarchy_closed_form` answers by nested
nullspace bases when no inequality or bound is active; :func:`solve_hierarchy_daqp` is
DAQP's native hierarchical QP.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .active_face import solve_on_active_face, solve_proximal, strong_rows
from .equality_box_qp import EqualityBoxQP
from .hard_constraints import HardConstraints
from .level_rows import LevelRows, StackedRows
from .problem import QPProblem, primal_violation
from .registry import make_solver
from .result import checked_status
from .solver import TIME_LIMIT, QPSolver

#: after a level's box QP missed twice in a row, it is tried again once in so many calls of that level
BOX_PROBE = 10
#: a pinned higher level whose rows miss by more than this (row units) rejects the pinned route
PIN_TOL = 1e-7


@dataclass(frozen=True, eq=False)
class HierarchyResult:
    """Outcome of a hierarchy solve (immutable).

    Attributes:
        x: solution (n,) (never NaN: a failed level keeps what the higher levels achieved).
        residuals: per level, norm of its equality error and inequality violation at x.
        relaxed: per level, True when its inequalities could not all hold (slack > tol).
        status: ``"solved"``, ``"inaccurate"`` (a level QP was inaccurate), ``"failed"`` (a
            level fell back to the higher levels' answer), ``"infeasible"`` (the hard
            constraints cannot hold), or (DAQP's route) ``"max_iter"`` / ``"time_limit"``.
        route: ``"pinned"``, ``"cascade"``, ``"closed_form"`` or ``"daqp_hierarchical"``.
        iterations: solver iterations summed over the QPs.
        solve_time: wall time in seconds.
    """

    x: np.ndarray
    residuals: tuple[float, ...]
    relaxed: tuple[bool, ...]
    status: str
    route: str
    iterations: int
    solve_time: float

    @property
    def ok(self) -> bool:
        """True for ``solved`` or ``inaccurate``."""
        return self.status in ("solved", "inaccurate")


@dataclass(eq=False)
class _LevelQP:
    """Preallocated arrays of one level's QP and its persistent solver."""

    H: np.ndarray
    g: np.ndarray
    A: np.ndarray
    b: np.ndarray
    C: np.ndarray
    l: np.ndarray
    u: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    solver: QPSolver | None = None
    cost_key: tuple | None = None
    H_version: int = 0

    @classmethod
    def allocate(cls, n: int, mi_k: int, me: int, mi: int) -> _LevelQP:
        """Buffers for n variables plus ``mi_k`` slacks (identity Hessian block, ``-I`` in the
        last ``mi_k`` rows), ``me`` equality rows and ``mi`` two-sided rows."""
        nx = n + mi_k
        H = np.zeros((nx, nx))
        H[n:, n:] = np.eye(mi_k)
        C = np.zeros((mi, nx))
        C[mi - mi_k :, n:] = -np.eye(mi_k)
        return cls(H, np.zeros(nx), np.zeros((me, nx)), np.zeros(me), C, np.full(mi, -np.inf), np.zeros(mi),
                   np.full(nx, -np.inf), np.full(nx, np.inf))  # fmt: skip

    def problem(self) -> QPProblem:
        return QPProblem(self.H, self.g, self.A, self.b, self.C, self.l, self.u, self.lb, self.ub)

    def solve(self, workspace: HierarchyWorkspace):
        if self.solver is None:
            self.solver = workspace.make(self.problem())
        else:
            self.solver.update(P=self.H, q=self.g, A=self.A, b=self.b, C=self.C, l=self.l, u=self.u, lb=self.lb, ub=self.ub)
        return self.solver.solve()


@dataclass(eq=False)
class HierarchyWorkspace:
    """What :func:`solve_hierarchy` keeps between calls: one persistent solver and buffer set
    per level and route, rebuilt only when that level's sizes change.

    Args:
        solver: QP solver name (:func:`~occtrl.qp.solver_names`).
        options: solver settings in its own names.
        max_iter, time_limit: bounds of every QP (see :class:`~occtrl.qp.QPSolver`).
        pinned_first: try the one-QP pinned route before the cascade.
        equality_box: give each QP first to :class:`EqualityBoxQP` (exact when it answers;
            False: every QP goes to ``solver``).
    """

    solver: str = "daqp"
    options: dict[str, Any] = field(default_factory=dict)
    max_iter: int | None = None
    time_limit: float = TIME_LIMIT
    pinned_first: bool = True
    equality_box: bool = True
    boxes: dict[tuple, EqualityBoxQP] = field(default_factory=dict, repr=False)
    box_iterations: int = 0
    box_misses: dict[tuple, int] = field(default_factory=dict, repr=False)
    stack: StackedRows | None = field(default=None, repr=False)
    _qps: dict[tuple, _LevelQP] = field(default_factory=dict, repr=False)

    def level_rows(self, n: int, sizes: list[tuple[int, int]]) -> list[LevelRows]:
        """Level row buffers of ``(me, mi)`` rows, views of one stacked block (kept while the
        sizes hold): a caller that writes its levels there saves the pinned route its copies
        and gets every residual from one product."""
        if self.stack is None or self.stack.A.shape[1] != n or self.stack.sizes != list(sizes):
            self.stack = StackedRows.allocate(n, list(sizes))
        return self.stack.levels

    def make(self, problem: QPProblem, warm_start: bool = True) -> QPSolver:
        """A solver of this workspace's kind for ``problem``."""
        return make_solver(self.solver, problem, warm_start=warm_start, max_iter=self.max_iter, time_limit=self.time_limit, options=self.options)

    def level(self, key: tuple, n: int, mi_k: int, me: int, mi: int) -> _LevelQP:
        """The buffers of ``key`` sized (n + mi_k, me, mi), reallocated when the sizes change."""
        qp = self._qps.get(key)
        if qp is None or qp.A.shape != (me, n + mi_k) or qp.C.shape[0] != mi:
            qp = self._qps[key] = _LevelQP.allocate(n, mi_k, me, mi)
        return qp


def _fill_cost(qp: _LevelQP, lv: LevelRows, n: int, mu: float, metric: np.ndarray) -> None:
    """``H = A'A + mu M`` and ``g = -A'b`` of a level (x block only); H is recomputed only
    when A, mu or M changed (a constant posture level: the same H every step). The key
    holds M's values, not its id: a metric changed in place is a new metric."""
    key = (lv.A.tobytes() if lv.A_version is None else lv.A_version, mu, metric.tobytes())
    if key != qp.cost_key:
        np.matmul(lv.A.T, lv.A, out=qp.H[:n, :n])
        qp.H[:n, :n] += mu * metric
        qp.cost_key = key
        qp.H_version += 1
    g = qp.g if qp.g.shape[0] == n else qp.g[:n]
    np.matmul(lv.b, lv.A, out=g)  # b'A = (A'b)'
    np.negative(g, out=g)


def _fill_hard(qp: _LevelQP, hard: HardConstraints, n: int, bounds: bool = True) -> None:
    """The hard rows first (equalities and two-sided rows), and the bounds of x."""
    me_h, mi_h = hard.n_eq, hard.n_in
    if me_h:
        qp.A[:me_h, :n] = hard.A
        qp.b[:me_h] = hard.b
    if mi_h:
        qp.C[:mi_h, :n] = hard.C
        qp.l[:mi_h] = hard.l
        qp.u[:mi_h] = hard.u
    if bounds:
        qp.lb[:n] = hard.lb
        qp.ub[:n] = hard.ub


def _solve_pinned_stacked(stack: StackedRows, hard, n, damping, metric, ws) -> tuple[np.ndarray, int] | None:
    """The pinned route on stacked rows without hard equalities or rows: the box QP on the
    higher levels' block (a slice, no copy), accepted when every inequality row holds
    (else None: the general route decides)."""
    levels = stack.levels
    last = levels[-1]
    qp = ws.level(("pinned cost",), n, 0, 0, 0)
    _fill_cost(qp, last, n, damping + last.damping, metric)
    box = ws.boxes.get(("pinned",))
    if box is None or box.n != n:
        box = ws.boxes[("pinned",)] = EqualityBoxQP(n)
    me = stack.eq[-2]
    x = box.solve(qp.H, qp.g, stack.A[:me], stack.b[:me], hard.lb, hard.ub, H_key=(id(qp), qp.H_version))
    if x is None:  # (an answer lies within the bounds exactly)
        return None
    if stack.G.shape[0] and np.maximum.reduce(stack.G @ x - stack.h) > 1e-9:
        return None  # an inequality (pinned, or the last level's: nonzero slack) is violated
    return x, box.iterations


def _solve_pinned(levels, hard, n, damping, metric, ws) -> tuple[np.ndarray, int] | None:
    """The last level's QP with every higher level's rows hard, or None when infeasible or
    when a pinned row misses by more than :data:`PIN_TOL`."""
    hi, last = levels[:-1], levels[-1]
    me = hard.n_eq + sum(lv.n_eq for lv in hi)
    mi = hard.n_in + sum(lv.n_in for lv in hi) + last.n_in
    qp = ws.level(("pinned",), n, last.n_in, me, mi)
    _fill_cost(qp, last, n, damping + last.damping, metric)
    _fill_hard(qp, hard, n, bounds=False)  # the fast route reads the bounds from ``hard``
    re, ri = hard.n_eq, hard.n_in
    for lv in hi:
        if lv.n_eq:
            qp.A[re : re + lv.n_eq, :n] = lv.A
            qp.b[re : re + lv.n_eq] = lv.b
            re += lv.n_eq
        if lv.n_in:
            qp.C[ri : ri + lv.n_in, :n] = lv.G
            qp.u[ri : ri + lv.n_in] = lv.h
            ri += lv.n_in
    if last.n_in:
        qp.C[ri:, :n] = last.G
        qp.u[ri:] = last.h
    x = _box_level(qp, hard, n, ws, ("pinned",))
    if x is not None:  # exact: the pins hold to 1e-9 by construction
        return x, ws.box_iterations
    qp.lb[:n], qp.ub[:n] = hard.lb, hard.ub
    res = qp.solve(ws)
    if not res.usable:
        return None
    x = np.minimum(np.maximum(res.x[:n], hard.lb), hard.ub)
    iterations = res.iterations
    nh = hard.n_eq
    if re > nh and np.abs(qp.A[nh:, :n] @ x - qp.b[nh:]).max() > PIN_TOL:
        return None
    m_hi = ri - hard.n_in
    if m_hi and (qp.C[hard.n_in : ri, :n] @ x - qp.u[hard.n_in : ri]).max() > PIN_TOL:
        return None
    return x, iterations


def _box_level(qp: _LevelQP, hard: HardConstraints, n: int, ws: HierarchyWorkspace, key: tuple) -> np.ndarray | None:
    """A level's QP by :class:`EqualityBoxQP` (its equalities and the bounds, slacks at zero)
    when its answer also satisfies every inequality row (hard, pinned, and the level's own,
    whose slack is then zero): the optimum of a relaxation that is feasible is the optimum.
    After two misses in a row, that key's calls skip it but for one in :data:`BOX_PROBE`
    (a pushed WBC's levels miss 99 % of the time, 0.13 ms each; an IK's rare miss costs
    nothing after)."""
    ws.box_iterations = 0
    misses = ws.box_misses.get(key, 0)
    if not ws.equality_box or (misses >= 2 and misses % BOX_PROBE):
        ws.box_misses[key] = misses + 1
        return None
    box = ws.boxes.get(key)
    if box is None or box.n != n:
        box = ws.boxes[key] = EqualityBoxQP(n)
    x = box.solve(qp.H[:n, :n], qp.g[:n], qp.A[:, :n], qp.b, hard.lb, hard.ub, H_key=(id(qp), qp.H_version))
    ws.box_iterations = box.iterations
    if x is not None and qp.C.shape[0]:
        Cx = qp.C[:, :n] @ x
        if np.any(Cx > qp.u + 1e-9) or np.any(Cx < qp.l - 1e-9):
            x = None
    ws.box_misses[key] = 0 if x is not None else misses + 1  # (x None: an answer lies within the bounds exactly)
    return x


def _solve_frozen(qp: _LevelQP, n: int, x_prev: np.ndarray, ws: HierarchyWorkspace, tol: float = 1e-9) -> np.ndarray | None:
    """A level's QP again with the bounds active at the previous level's answer frozen and
    the equality rows (hard and pinned) reduced to full row rank.

    An active-set solver fails when pinned rows and active bounds outnumber the variables
    (a level that was infeasible because of the bounds): the frozen variables keep what the
    higher levels achieved, and the row combinations that only involve frozen variables hold
    by construction, so strictness is kept.
    """
    nx = qp.H.shape[0]
    at = np.flatnonzero((x_prev <= qp.lb[:n] + tol) | (x_prev >= qp.ub[:n] - tol))
    keep = np.setdiff1d(np.arange(nx), at)
    xB = x_prev[at]
    A = qp.A[:, keep]
    b = qp.b - qp.A[:, at] @ xB
    if A.shape[0]:
        U, sv, _ = np.linalg.svd(A, full_matrices=False)
        r = int(np.sum(sv > 1e-9 * max(1.0, sv.max(initial=0.0))))
        A, b = U[:, :r].T @ A, U[:, :r].T @ b
    sub = QPProblem(qp.H[np.ix_(keep, keep)], qp.g[keep] + qp.H[np.ix_(keep, at)] @ xB, A, b, qp.C[:, keep],
                    qp.l - qp.C[:, at] @ xB, qp.u - qp.C[:, at] @ xB, qp.lb[keep], qp.ub[keep])  # fmt: skip
    res = ws.make(sub, warm_start=False).solve()
    if not res.usable:
        return None
    x = np.empty(nx)
    x[keep] = res.x
    x[at] = xB
    return x


def _pin_higher_levels(qp: _LevelQP, prev: _LevelQP, lp: LevelRows, hard: HardConstraints, n: int, x: np.ndarray,
                       w: np.ndarray, me_h: int, mi_h: int, m_hi: int, n_in_prev: int) -> None:  # fmt: skip
    """Level k's rows of the higher levels: those of level k-1's QP plus level k-1 itself,
    every one of them (hard rows included) admitting the latest answer x exactly."""
    pme, pmh = prev.A.shape[0], prev.C.shape[0] - n_in_prev
    qp.A[:pme, :n] = prev.A[:, :n]
    qp.b[:pme] = prev.b
    qp.C[:pmh, :n] = prev.C[:pmh, :n]
    qp.l[:pmh] = prev.l[:pmh]
    qp.u[:pmh] = prev.u[:pmh]
    qp.lb[:n], qp.ub[:n] = prev.lb[:n], prev.ub[:n]
    qp.A[pme:, :n] = lp.A
    qp.C[pmh:m_hi, :n] = lp.G
    qp.u[pmh:m_hi] = lp.h + w
    # the pins at the latest answer: exactly consistent (each level moves the earlier pins
    # by its solver tolerance only, and active-set solvers reject pins that are
    # inconsistent by 1e-10 when bounds are active); the hard rows widened by what x misses
    # them by (the solver's tolerance), so that x is a feasible point of this level
    np.matmul(qp.A[me_h:, :n], x, out=qp.b[me_h:])
    np.maximum(qp.u[mi_h:m_hi], qp.C[mi_h:m_hi, :n] @ x, out=qp.u[mi_h:m_hi])
    if mi_h:
        Cx = hard.C @ x
        np.minimum(hard.l, Cx, out=qp.l[:mi_h])
        np.maximum(hard.u, Cx, out=qp.u[:mi_h])


def _solve_level(qp: _LevelQP, lv: LevelRows, hard: HardConstraints, n: int, k: int, x: np.ndarray, strong: tuple,
                 ws: HierarchyWorkspace) -> tuple[np.ndarray | None, np.ndarray, np.ndarray, str, int]:  # fmt: skip
    """One level's QP: the box QP, else the solver, else (a degenerate vertex) for k = 0 by
    DAQP's proximal iterations, for k > 0 on the face of the higher levels' optimal set
    (:func:`~occtrl.qp.active_face.solve_on_active_face`), else with the active bounds frozen. Returns (x and slacks or None, row multipliers,
    bound multipliers, solver status, iterations)."""
    nx, mi = qp.H.shape[0], qp.C.shape[0]
    zc, zb = np.zeros(mi), np.zeros(nx)
    sol = _box_level(qp, hard, n, ws, ("cascade", k))
    if sol is not None:
        return (np.concatenate([sol, np.zeros(lv.n_in)]) if lv.n_in else sol), zc, zb, "solved", ws.box_iterations
    res = qp.solve(ws)
    iters, status = max(res.iterations, 0), res.status
    if res.usable:
        return res.x, res.z, res.z_box, status, iters
    if not k:  # the top level: the dual active set fails on ill-conditioned degenerate QPs
        res = solve_proximal(qp.problem(), ws) if ws.solver == "daqp" else res
        iters += max(res.iterations, 0)
        return (res.x, res.z, res.z_box, res.status, iters) if res.usable else (None, zc, zb, res.status, iters)
    strong_c, strong_b = strong
    x_bar = np.concatenate([x, np.maximum(lv.G @ x - lv.h, 0.0)])  # the slacks that make x feasible
    face = solve_on_active_face(qp.problem(), x_bar, np.r_[strong_c, np.zeros(lv.n_in, bool)],
                                np.r_[strong_b, np.zeros(lv.n_in, bool)], ws)  # fmt: skip
    if face is not None:
        return face[0], face[1], face[2], "solved", iters
    frozen = _solve_frozen(qp, n, x, ws)
    return frozen, zc, zb, status if frozen is None else "solved", iters


def _cascade(levels, hard, n, damping, metric, ws, slack_tol) -> tuple[np.ndarray, list[bool], str, int]:
    """One QP per level; returns x, relaxed flags, status, iterations. The rows each level
    held with a positive multiplier (``strong``) are carried down: a lower level whose QP
    fails at a degenerate vertex is solved on their face."""
    x = np.zeros(n)
    relaxed: list[bool] = []
    status, iters = "solved", 0
    me_h, mi_h = hard.n_eq, hard.n_in
    me, m_hi = me_h, mi_h  # rows of the hard constraints and of the higher levels so far
    prev: _LevelQP | None = None
    w = np.zeros(0)
    strong = (np.zeros(mi_h, bool), np.zeros(n, bool))
    for k, lv in enumerate(levels):
        qp = ws.level(("cascade", k), n, lv.n_in, me, m_hi + lv.n_in)
        mu = damping + lv.damping
        _fill_cost(qp, lv, n, mu, metric)
        if prev is None:
            _fill_hard(qp, hard, n)
        else:
            _pin_higher_levels(qp, prev, levels[k - 1], hard, n, x, w, me_h, mi_h, m_hi, levels[k - 1].n_in)
        qp.C[m_hi:, :n] = lv.G
        qp.u[m_hi:] = lv.h
        sol, zc, zb, st, it = _solve_level(qp, lv, hard, n, k, x, strong, ws)
        iters += it
        if st == "inaccurate" and status == "solved":
            status = "inaccurate"
        if sol is None:
            if k == 0 and st == "infeasible":
                return x, relaxed + [False] * (len(levels) - k), "infeasible", iters
            status = "failed"  # never pass NaN down: keep what the higher levels achieved
            sol = np.concatenate([x, np.zeros(lv.n_in)])
        # pin the next levels to a point exactly within the bounds (solver tolerance may
        # leave it 1e-9 outside, which ALM/ADMM solvers then report as infeasible)
        x = np.minimum(np.maximum(sol[:n], hard.lb), hard.ub)
        at_bound = (x <= hard.lb) | (x >= hard.ub)
        strong = (np.r_[strong[0], np.zeros(lv.n_in, bool)] | strong_rows(zc, mu, x),
                  strong[1] | strong_rows(zb[:n], mu, x) | (at_bound if not zb.any() else False))  # fmt: skip
        w = np.maximum(lv.G @ x - lv.h, 0.0)
        relaxed.append(bool(w.max(initial=0.0) > slack_tol))
        me += lv.n_eq
        m_hi += lv.n_in
        prev = qp
    return x, relaxed, status, iters


def solve_hierarchy(
    levels: Sequence[LevelRows],
    hard: HardConstraints,
    workspace: HierarchyWorkspace,
    damping: float = 0.0,
    metric: np.ndarray | None = None,
    slack_tol: float = 1e-7,
) -> HierarchyResult:
    """Solve a strict hierarchy exactly (lexicographic optimum, module docstring).

    Args:
        levels: rows of each level, highest priority first (n columns each).
        hard: constraints that hold at every level (must be feasible).
        workspace: persistent solvers and buffers (keep it between calls).
        damping: Tikhonov weight mu on ``||x||^2_M`` at every level (units of b^2 / x^2):
            bounded steps near singular configurations.
        metric: (n, n) positive definite metric M of the damping (identity when None).
        slack_tol: an inequality slack above this marks a level as relaxed.

    Returns:
        :class:`HierarchyResult` (route ``"pinned"`` when the one-QP route held, else
        ``"cascade"``).
    """
    t0 = time.perf_counter()
    n = hard.n
    metric = np.eye(n) if metric is None else metric
    stack = workspace.stack if workspace.stack is not None and workspace.stack.owns(levels) else None
    route, pinned = "cascade", None
    if workspace.pinned_first and len(levels) > 1:
        if stack is not None and workspace.equality_box and not (hard.n_eq or hard.n_in):
            pinned = _solve_pinned_stacked(stack, hard, n, damping, metric, workspace)
        if pinned is None:
            pinned = _solve_pinned(levels, hard, n, damping, metric, workspace)
    if pinned is not None:
        x, iters = pinned
        route, status, relaxed = "pinned", "solved", None
    else:
        x, relaxed, status, iters = _cascade(levels, hard, n, damping, metric, workspace, slack_tol)
    if stack is not None:
        residuals, v = stack.residuals(x)
        if relaxed is None:
            relaxed = ((False,) * len(levels) if not v.shape[0] else
                       [bool(c > a and np.maximum.reduce(v[a:c]) > slack_tol) for a, c in zip(stack.ineq[:-1], stack.ineq[1:])])  # fmt: skip
    else:
        residuals = [lv.residual(x) for lv in levels]
        if relaxed is None:
            relaxed = [lv.violation(x) > slack_tol for lv in levels]
    x.flags.writeable = False
    return HierarchyResult(x, tuple(residuals), tuple(relaxed), status, route, iters, time.perf_counter() - t0)


def _readonly(x: np.ndarray) -> np.ndarray:
    x = np.array(x, dtype=float)
    x.flags.writeable = False
    return x


def solve_hierarchy_closed_form(
    levels: Sequence[LevelRows],
    hard: HardConstraints,
    damping: float = 0.0,
    metric: np.ndarray | None = None,
    tol: float = 1e-9,
    rank_tol: float = 1e-9,
) -> HierarchyResult | None:
    """The strict answer when no bound or inequality is active, or None.

    Solves the same damped level problems as :func:`solve_hierarchy` without the bounds,
    the two-sided hard rows and the inequality rows, by nested nullspace bases
    (x = x_{k-1} + Z_k z, Z_k an orthonormal basis of the nullspace of the hard equalities
    and the higher levels' rows, eq. 71): level k minimises
    ``||A_k x - b_k||^2 + mu_k ||x||^2_M`` over z in closed form. If the result satisfies every
    bound and inequality it is also the constrained lexicographic optimum (the optimum of a
    relaxation that is feasible); otherwise None.

    An undamped level (``mu_k = 0``, the default, and the hard equalities always) is solved by
    the pseudo-inverse of ``A_k Z_k`` from its SVD, keeping the singular values above
    ``rank_tol * max(1, s_max)`` (the same rank that shrinks Z_k): rank-deficient levels and
    levels with fewer rows than free dimensions give the minimum-(Euclidean-)norm exact
    hierarchical solution, that of Siciliano & Slotine's recursive formula.

    Args:
        levels: rows of each level, highest priority first (n columns each).
        hard: its equalities are solved first, exactly; its bounds and rows only checked.
        damping: Tikhonov weight mu on ``||x||^2_M`` at every level (0: none).
        metric: (n, n) positive definite metric M of the damping (identity when None).
        tol: violation of a bound, hard row or inequality (row units) that rejects x.
        rank_tol: relative singular-value threshold of the rank (see above).

    Returns:
        :class:`HierarchyResult` (route ``"closed_form"``), or None.
    """
    t0 = time.perf_counter()
    n = hard.n
    metric = np.eye(n) if metric is None else metric
    x = np.zeros(n)
    Z = np.eye(n)
    rows = [LevelRows(hard.A, hard.b, np.zeros((0, n)), np.zeros(0))] if hard.n_eq else []  # solved exactly (lstsq)
    for i, lv in enumerate(rows + list(levels)):
        if lv.n_eq and Z.shape[1]:
            M = lv.A @ Z
            r = lv.b - lv.A @ x
            mu = 0.0 if (i == 0 and rows) else damping + lv.damping  # the hard equalities undamped
            U, s, Vt = np.linalg.svd(M, full_matrices=True)
            rank = int(np.sum(s > rank_tol * max(1.0, s.max(initial=0.0))))
            if mu == 0.0:  # minimum-norm least squares: M'M is singular on rank-deficient levels
                z = Vt[:rank].T @ ((U[:, :rank].T @ r) / s[:rank])
            else:
                ZM = Z.T @ metric
                z = np.linalg.solve(M.T @ M + mu * (ZM @ Z), M.T @ r - mu * (ZM @ x))
            x = x + Z @ z
            Z = Z @ Vt[rank:].T
    if hard.n_eq and np.abs(hard.A @ x - hard.b).max() > tol:
        return None  # inconsistent hard equalities: the cascade reports it
    if hard.violation(x) > tol or any(lv.violation(x) > tol for lv in levels):
        return None
    k = len(levels)
    return HierarchyResult(_readonly(x), tuple(lv.residual(x) for lv in levels), (False,) * k, "solved", "closed_form", 0,
                           time.perf_counter() - t0)  # fmt: skip


def _daqp_status(x: np.ndarray, flag: int, iters: int, max_iter: int, timed_out: bool, hard: HardConstraints,
                 first: tuple, tol: float) -> tuple[np.ndarray, str]:  # fmt: skip
    """x (finite) and the status of DAQP's hierarchical solve, checked on the hard constraints.

    DAQP's exit flags (``include/constants.h``): 1 optimal, 2 soft optimal, -1 infeasible, -2
    cycling, -3 unbounded, -4 iteration limit, -5 nonconvex, -6 initial working set
    overdetermined, -7 time limit; its hierarchical loop (``src/hierarchical.c``) turns any
    failed level (also the iteration limit, counted over all levels) into 3 and restores the
    point of the levels above. A failure with the hard rows violated is ``"infeasible"`` when
    DAQP, given the hard level ``first`` alone, says so."""
    import daqp

    from .backends.daqp_solver import EXIT_FLAGS

    x = np.array(x, float) if np.all(np.isfinite(x)) else np.zeros(hard.n)
    r, size = primal_violation(x, hard.A, hard.b, hard.C, hard.l, hard.u, hard.lb, hard.ub, scale=True)
    if flag in (1, 2):  # the solver's optimum, trusted as far as its primal residual holds
        return x, checked_status("solved", r, size, tol)
    status = "max_iter" if iters >= max_iter else "time_limit" if timed_out else EXIT_FLAGS.get(flag, "failed")
    if status == "failed" and r > tol * (1 + size) and first[0].shape[0]:
        status = "infeasible" if int(daqp.solve(None, None, *first, iter_limit=max_iter)[2]) == -1 else "failed"
    return x, status


def solve_hierarchy_daqp(levels: Sequence[LevelRows], hard: HardConstraints, slack_tol: float = 1e-7,
                         max_iter: int = 10000, time_limit: float = TIME_LIMIT, feasibility_tol: float = 1e-6) -> HierarchyResult:  # fmt: skip
    """DAQP 0.11's native hierarchical (lexicographic) least-distance QP (Arnstrom, Bemporad &
    Axehill, DAQP), one call.

    Each level's rows are soft constraints ``bl <= M x <= bu`` (equalities bl = bu); DAQP
    minimises their violation level by level (slack weight 1/rho_soft = 1e8 against
    ``||x||^2``, i.e. an implicit damping of 1e-8 that the caller cannot change) and then
    freezes it. The bounds and the hard rows are DAQP's first level: when they are feasible
    they hold at every level.

    Status: ``"solved"`` only when DAQP reports an optimum and x meets the hard constraints to
    ``feasibility_tol * (1 + max(|x|, |A x|, |C x|))`` (``"inaccurate"`` up to the square root of
    it, else ``"failed"``, as :class:`~occtrl.qp.QPSolver`); ``"infeasible"`` (hard constraints),
    ``"max_iter"`` (``max_iter`` iterations over all levels), ``"time_limit"``, or ``"failed"``
    (a level failed; x is what the levels above achieved).

    Measured (tests/test_hierarchy.py, tests/test_ik.py): agrees with the exact lexicographic
    answer to 1e-5 on random feasible hierarchies and with the cascade to 1e-3 on a Talos
    step; on an infeasible level DAQP freezes approximate slacks (a level-1 residual 1 %
    above the optimum on a random 10-variable problem), so :func:`solve_hierarchy` is the
    exact route. No warm start: the Python ``daqp.Model`` cannot be set up without a Hessian.
    """
    import daqp

    t0 = time.perf_counter()
    n, big = hard.n, 1e30
    blocks = [np.vstack([hard.A, hard.C])] + [np.vstack([lv.A, lv.G]) for lv in levels]
    bu = [np.minimum(hard.ub, big), hard.b, np.minimum(hard.u, big)] + [np.r_[lv.b, lv.h] for lv in levels]
    bl = [np.maximum(hard.lb, -big), hard.b, np.maximum(hard.l, -big)] + [np.r_[lv.b, np.full(lv.n_in, -big)] for lv in levels]
    sizes = [hard.n_eq + hard.n_in] + [lv.n_eq + lv.n_in for lv in levels]
    bp = (n + np.cumsum(sizes)).astype(np.int32)  # bp[0]: end of the hard level (= n: the bounds alone)
    M, bu_, bl_ = np.vstack(blocks), np.concatenate(bu), np.concatenate(bl)
    sense = np.zeros(bu_.shape[0], dtype=np.int32)
    x, _, flag, info = daqp.solve(None, None, M, bu_, bl_, sense, break_points=bp, iter_limit=max_iter, time_limit=time_limit)
    it, m0 = int(info["iterations"]), bp[0]
    first = (M[: sizes[0]], bu_[:m0], bl_[:m0], sense[:m0])
    x, status = _daqp_status(x, int(flag), it, max_iter, time.perf_counter() - t0 >= time_limit, hard, first, feasibility_tol)
    return HierarchyResult(_readonly(x), tuple(lv.residual(x) for lv in levels), tuple(lv.violation(x) > slack_tol for lv in levels),
                           status, "daqp_hierarchical", it, time.perf_counter() - t0)  # fmt: skip
