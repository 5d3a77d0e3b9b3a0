"""Prioritised whole-body inverse kinematics: one interface, strict / weighted / nullspace.

The IK is a problem (constants: robot, levels of tasks, limits, mode, solver, weights, built
once), a workspace (:class:`~occtrl.ik.ik_workspace.IKWorkspace`: kinematics, preallocated
rows and bounds, persistent QP solvers) and a result (:class:`~occtrl.ik.ik_info.IKInfo`,
immutable) per step.
"""

from __future__ import annotations

import math
import numbers
import time
import warnings
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from .._validation import as_array, check_real
from ..exceptions import InputError, JointLimitWarning, UnknownNameError
from ..qp import QPProblem, make_solver
from ..qp.level_rows import LevelRows, new_version
from ..robots.robot import Robot
from .frame_rows import miss_measure
from .ik_info import IKInfo, StepRecord
from .ik_workspace import IKWorkspace, slot_kind
from .limits import JointPositionLimit, JointVelocityLimit, Limit
from .solvers import HIERARCHIES, solve_nullspace, solve_strict, solve_weighted
from .tasks import Task

MODES = ("strict", "weighted", "nullspace")
#: QP solvers the IK's strict and weighted modes run on (dense problems; names of occtrl.qp)
SOLVERS = ("daqp", "proxqp", "osqp", "qpoases", "highs")


def _metric(joint_weight, nv: int) -> tuple[np.ndarray, np.ndarray]:
    """(M = W^-1, W^1/2) of a joint-space weight given as scalar, (nv,) or (nv, nv)."""
    W = np.array(1.0 if joint_weight is None else joint_weight, dtype=float)
    if W.ndim == 0:
        W = float(W) * np.eye(nv)
    elif W.shape == (nv,):
        W = np.diag(W)
    if W.shape != (nv, nv) or not np.all(np.isfinite(W)):
        raise InputError(f"IK: joint_weight must be a scalar, ({nv},) or ({nv}, {nv}) finite array")
    lam, V = np.linalg.eigh(0.5 * (W + W.T))
    if lam.min() <= 0:
        raise InputError("IK: joint_weight must be positive definite")
    return (V / lam) @ V.T, (V * np.sqrt(lam)) @ V.T


def _split_levels(levels, mode: str) -> tuple[list[list[Task]], list[Limit]]:
    """Tasks per level and the limits found among them (checked)."""
    if isinstance(levels, Task) or not levels:
        raise InputError("IK: levels must be a non-empty list of lists of tasks")
    found: list[Limit] = []
    out: list[list[Task]] = []
    for k, level in enumerate(levels):
        if isinstance(level, (Task, Limit)):
            level = [level]
        tasks = []
        for t in level:
            if isinstance(t, Limit):
                found.append(t)
            elif isinstance(t, Task):
                tasks.append(t)
            else:
                raise InputError(f"IK: level {k} holds {type(t).__name__}, not a Task or Limit")
        if mode == "nullspace" and any(not t.equality for t in tasks):
            bad = next(t for t in tasks if not t.equality)
            raise InputError(f"IK: nullspace mode handles equality tasks only; level {k} holds {bad.name} (use mode='strict')")
        out.append(tasks)
    return out, found


class IK:
    """Velocity-level prioritised IK on the configuration manifold of a Pinocchio robot.

    Each step linearises every task at q (one kinematics pass), solves for the tangent
    displacement dq = v dt, and returns ``q_next = integrate(q, dq)`` (free-flyer included).

    Modes:
        ``"strict"``: lexicographic hierarchy of any depth, equalities and inequalities at any
            level; a lower level never changes what a higher level achieved
            (:func:`occtrl.qp.solve_hierarchy`: one QP with every higher level pinned to zero
            residual when they are feasible, else the cascade of one QP per level), or DAQP's
            native hierarchical QP with ``hierarchy="daqp"``.
        ``"weighted"``: one QP, level k weighted by ``level_weights[k]`` (Fig. 16).
        ``"nullspace"``: analytic projections (eq. 71-73), equality-only levels; with
            ``priorities`` the projectors become generalized projectors whose entries in [0, 1]
            move a level continuously from strict priority (1) to none (0).
    Joint limits (position and velocity by default) are hard in every mode.

    Args:
        robot: the robot.
        levels: list of levels, highest priority first, each a list of tasks; a
            :class:`Limit` may be put in any level (limits are hard everywhere anyway).
        mode: ``"strict"``, ``"weighted"`` or ``"nullspace"``.
        solver: QP solver of the strict and weighted modes (:data:`SOLVERS`, names of
            :mod:`occtrl.qp`): ``"daqp"`` (default), ``"proxqp"``, ``"osqp"`` ...
        hierarchy: strict mode: ``"cascade"`` (exact, on ``solver``) or ``"daqp"`` (DAQP's
            hierarchical QP in one call, implicit damping 1e-8).
        damping: Tikhonov weight on ||dq||^2 (units [error]^2 / [tangent]^2): keeps steps
            bounded at singular configurations.
        limits: hard limits; default joint-position and joint-velocity limits of the URDF.
        level_weights: weighted mode: weight of each level (default 1e4, 1e2, 1, ...).
        joint_weight: joint-space weight W^q (scalar, (nv,) or (nv, nv)) of Fig. 16: the
            damping uses the metric W^q^-1, the nullspace mode dq = W^1/2 y.
        priorities: nullspace mode: (L, L) array, [k, j] (j < k) the priority in [0, 1] of
            level j over level k (default 1: strict).
        correct_top_level: when a step moves a point 10 cm from a level-0 frame by more
            than ``top_level_tol`` (m) at second order (its classical acceleration at v = dq, one forward
            pass), project the configuration back onto them by Gauss-Newton (within the position
            limits): the linearised step keeps them to first order only, and a 0.1 rad step
            of a leg would move a held foot by millimetres.
        top_level_tol: see ``correct_top_level`` (default 1e-6: held feet move less than
            about a micrometre per step).
        fast_path: strict mode: first solve the levels in closed form without bounds and
            inequalities; when that answer violates nothing it is the exact strict answer and
            the QPs are skipped.
        pin_feasible: strict mode: first try one QP, the last level's, with every higher
            level pinned to zero residual; when it is feasible it is the strict answer (each
            higher level achieves its best), else the cascade runs level by level.
        box_first: strict mode: give each QP first to the exact
            :class:`~occtrl.qp.equality_box_qp.EqualityBoxQP` (equalities and bounds; it
            declines what it cannot certify), ``solver`` only then; False sends every QP to
            ``solver``.

    Raises:
        InputError, UnknownNameError: bad levels, mode, solver or hierarchy.
    """

    def __init__(
        self,
        robot: Robot,
        levels: Sequence[Sequence[Task | Limit]],
        mode: str = "strict",
        solver: str = "daqp",
        damping: float = 1e-6,
        limits: Sequence[Limit] | None = None,
        level_weights: Sequence[float] | None = None,
        joint_weight: float | np.ndarray | None = None,
        priorities: np.ndarray | None = None,
        correct_top_level: bool = True,
        top_level_tol: float = 1e-6,
        fast_path: bool = False,
        pin_feasible: bool = True,
        hierarchy: str = "cascade",
        box_first: bool = True,
    ) -> None:
        if mode not in MODES:
            raise UnknownNameError("IK mode", mode, MODES)
        if solver not in SOLVERS:
            raise UnknownNameError("IK solver", solver, SOLVERS)
        if hierarchy not in HIERARCHIES:
            raise UnknownNameError("IK hierarchy", hierarchy, HIERARCHIES)
        if hierarchy == "daqp" and mode != "strict":
            raise InputError("IK: hierarchy='daqp' is DAQP's hierarchical QP: it needs mode='strict'")
        damping = check_real(damping, "IK: damping")
        self.robot = robot
        self.mode, self.solver, self.hierarchy = mode, solver, hierarchy
        self.damping = float(damping)
        self.levels, found_limits = _split_levels(levels, mode)
        self.limits = list(found_limits or [JointPositionLimit(robot), JointVelocityLimit(robot)]) if limits is None else [*limits, *found_limits]
        self._position_limit = JointPositionLimit(robot)
        L = len(self.levels)
        if level_weights is None:
            level_weights = [10.0 ** (2 * (L - 1 - k)) for k in range(L)]
        if len(level_weights) != L or any(not w > 0 for w in level_weights):
            raise InputError(f"IK: level_weights needs {L} positive values, got {level_weights}")
        self.level_weights = [float(w) for w in level_weights]
        self._metric, self._weight_sqrt = _metric(joint_weight, robot.nv)
        self.priorities = None if priorities is None else self._check_priorities(priorities, L)
        self.correct_top_level = bool(correct_top_level)
        self.top_level_tol = float(top_level_tol)
        self.fast_path = bool(fast_path)
        self.fast_steps = 0  # steps answered by the closed form (diagnostics)
        self._continuing = False  # this step starts where the last one ended
        self._floating_base = robot.floating_base
        self.workspace = IKWorkspace.create(robot, L, solver, pinned_first=bool(pin_feasible), box_first=bool(box_first))

    @property
    def state(self):
        """The kinematics of the last step (:class:`~occtrl.ik.RobotState`)."""
        return self.workspace.state

    @staticmethod
    def _check_priorities(priorities: np.ndarray, L: int) -> np.ndarray:
        P = np.array(priorities, dtype=float)
        if P.shape != (L, L) or not np.all(np.isfinite(P)) or (P < 0).any() or (P > 1).any():
            raise InputError(f"IK: priorities must be an ({L}, {L}) array with entries in [0, 1]")
        return P

    def set_priority(self, higher: int, lower: int, alpha: float) -> None:
        """Priority in [0, 1] of level ``higher`` over level ``lower`` (nullspace mode):
        1 strict, 0 none; change it during motion to reorder a hierarchy without a jump."""
        if self.mode != "nullspace":
            raise InputError("IK.set_priority: continuous priorities need mode='nullspace'")
        if not 0 <= higher < lower < len(self.levels):
            raise InputError(f"IK.set_priority: need 0 <= higher < lower < {len(self.levels)}, got {higher}, {lower}")
        if not 0.0 <= alpha <= 1.0:
            raise InputError(f"IK.set_priority: alpha must be in [0, 1], got {alpha}")
        if self.priorities is None:
            self.priorities = np.ones((len(self.levels),) * 2)
        self.priorities[lower, higher] = alpha

    # ------------------------------------------------------------------ step
    def _check_q(self, q: np.ndarray) -> tuple[np.ndarray, bool]:
        robot = self.robot
        last = self.workspace.ff_q
        self._continuing = last is not None and isinstance(q, np.ndarray) and q.dtype == last.dtype and q.shape == last.shape \
            and q.tobytes() == last.tobytes()
        if self._continuing:  # the configuration our last step returned: checked already
            return last.copy(), False
        q = as_array(q, "IK.step: q")  # copy: never touch the caller's array
        if q.shape != (robot.nq,):
            raise InputError(f"IK.step: q must have shape ({robot.nq},), got {q.shape}")
        if not math.isfinite(q.sum()):  # one reduction; NaN and inf propagate through the sum
            raise InputError(f"IK.step: q has non-finite entries at indices {np.flatnonzero(~np.isfinite(q)).tolist()}")
        if self._floating_base:
            nrm = math.sqrt(q[3:7] @ q[3:7])
            if nrm < 1e-9:
                raise InputError("IK.step: free-flyer quaternion q[3:7] is zero")
            if abs(nrm - 1.0) > 1e-9:  # keep q bit-identical otherwise (kinematics cache)
                q[3:7] /= nrm
        clamped = False
        if (q < robot.lower).any() or (q > robot.upper).any():
            bad = np.flatnonzero((q < robot.lower) | (q > robot.upper)).tolist()
            idx_q = list(robot.model.idx_qs)
            names = [robot.model.names[idx_q.index(i)] for i in bad[:5] if i in idx_q]
            warnings.warn(f"IK.step: configuration outside the joint limits at q indices {bad[:10]} "
                          f"(joints {names}); clamped", JointLimitWarning, stacklevel=3)  # fmt: skip
            q = robot.clamp(q)
            clamped = True
        return q, clamped

    def _prepare_plans(self) -> None:
        """Call every task's ``prepare`` (targets captured, hulls rebuilt) and re-lay the rows
        when a task's size, or whether it is written by the frame rows, changed."""
        ws = self.workspace
        st = ws.state
        for tasks in self.levels:
            for t in tasks:
                t.prepare(st)
        stale = ws.plans[0] is None
        if not stale:
            for sl in ws.varying:  # the slots of tasks whose size may change
                if sl.A.shape[0] != sl.task.dim:
                    stale = True
                    break
            for sl in ws.slots:  # a weight set since: is the task still plain?
                t = sl.task
                if sl.version != t.weight_version:
                    sl.version = t.weight_version
                    if slot_kind(t) != sl.kind:
                        stale = True
        if stale:
            ws.plans_for(self.levels)  # every level's rows re-laid in one block

    def _rows(self) -> list[LevelRows]:
        """Linearise every task into its level's preallocated rows (one slot per task, views
        of the stacked block): the plain frame and CoM tasks in one pass
        (:class:`~occtrl.ik.frame_rows.FrameRows`), the others by their ``write_rows``."""
        self._prepare_plans()
        ws = self.workspace
        st = ws.state
        ws.frames.write()
        changed = list(ws.frame_levels)
        for sl in ws.generic:
            t = sl.task
            if t.constant_rows and t.equality and sl.rows_version == t.weight_version:
                t.write_rhs(st, sl.b)  # A holds the constant rows written before
            else:
                changed[sl.level] = True
                t.write_rows(st, sl.A, sl.b)
                sl.rows_version = t.weight_version if t.constant_rows else -1
        if ws.lm_slots:  # Levenberg-Marquardt: lm_damping ||S e||^2 per task, summed per level
            for lv in ws.rows:
                lv.damping = 0.0
            for sl in ws.lm_slots:
                t = sl.task
                ws.rows[sl.level].damping += t.lm_damping * float(sl.b @ sl.b) / (t.gain * t.gain)
        for k, lv in enumerate(ws.rows):
            if changed[k] or lv.A_version is None:  # constant rows (a posture level) keep their stamp
                lv.A_version = new_version()
        return ws.rows

    def _record(self, lo: np.ndarray, hi: np.ndarray) -> StepRecord:
        """What the lazy reports of :class:`IKInfo` need, copied (before the level-0 rows are
        shifted by the anticipated remainder)."""
        ws = self.workspace
        stack = ws.qps.stack
        b = stack.b.copy()
        b.flags.writeable = False
        h = stack.h
        if h.shape[0]:
            h = h.copy()
            h.flags.writeable = False
        return StepRecord(b, h, ws.layout, tuple([t.gain for t in ws.tasks]), lo, hi, len(ws.rows))

    def _bounds(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """The joint limits of this step as bounds on dq, written into the workspace."""
        hard = self.workspace.hard
        lo, hi = hard.lb, hard.ub
        lo.fill(-np.inf)
        hi.fill(np.inf)
        for lim in self.limits:
            lim.write_bounds(self.workspace.state, dt, lo, hi)
        return lo, hi

    def _start_errors(self) -> None:
        """The level-0 equality tasks' errors at the step's start into ``e_start`` (their rows'
        order): from the rows themselves where the tasks are plain (b = -gain e), else from
        their ``compute_error``."""
        ws = self.workspace
        e = ws.e_start
        gains = [sl.task.gain for sl in ws.top_slots]
        if gains != ws.top_gain_list:  # the rows' gains (fixed in most controllers)
            r = 0
            for (_, m), g in zip(ws.top_sizes, gains):
                ws.top_gains[r : r + m] = g
                r += m
            ws.top_gain_list, ws.top_gain1 = gains, all(g == 1.0 for g in gains)
        if ws.top_gain1:
            np.negative(ws.rows[0].b, out=e)
        else:
            np.divide(ws.rows[0].b, ws.top_gains, out=e)
            np.negative(e, out=e)
        if ws.top_generic:
            self._generic_top_errors(e)

    def _generic_top_errors(self, e: np.ndarray, e0: np.ndarray | None = None) -> float:
        """The errors of the level-0 tasks that are not plain into ``e``; with ``e0``, their
        largest miss of the step's aim ``(1 - gain) e0`` (task units)."""
        ws = self.workspace
        worst, r = 0.0, 0
        for sl, (kind, m) in zip(ws.top_slots, ws.top_sizes):
            if not kind:
                e[r : r + m] = sl.task.compute_error(ws.state)
                if e0 is not None:
                    worst = max(worst, miss_measure(0, e[r : r + m] - (1.0 - sl.task.gain) * e0[r : r + m]))
            r += m
        return worst

    def _hold_top_level(self, q_next: np.ndarray, dq: np.ndarray, top: LevelRows, pinned: bool = False) -> np.ndarray:
        """Keep the level-0 equality tasks where the step put them, to ``top_level_tol``.

        The step is linearised: e(q (+) dq) = e + J dq + rho, rho the second-order and higher
        motion (a 0.1 rad leg step moves a held foot by millimetres). The errors are measured
        at q_next (one kinematics pass, the one the next step starts from); where they miss the
        step's aim ``(1 - gain) e`` by more than the tolerance at a point 10 cm from a frame
        (position + 0.1 m x orientation error; task units for other tasks), q_next is
        projected back by Gauss-Newton. The measured remainder rho of the plain tasks is also
        kept: the next step's rows anticipate it (``J dq = -gain e - rho``), so held frames
        move at third order and the projection is rarely needed.
        """
        ws = self.workspace
        e0, e1 = ws.e_start, ws.e_next
        ws.state.update(q_next)
        worst = ws.frames.errors()  # the plain tasks' errors into e1, and their worst miss
        if ws.top_generic:
            worst = max(worst, self._generic_top_errors(e1, e0))
        rho = ws.ff_next  # rho = e1 - e0 - J dq on the plain rows (J dq = A dq there)
        if pinned and ws.top_gain1 and not ws.top_generic:
            # the rows held exactly: J dq = -e0 - (the anticipation used), so rho = e1 + it
            if self._continuing:
                rho += e1
            else:
                rho[...] = e1
        else:
            np.subtract(e1, e0, out=rho)
            rho -= top.A @ dq
            rho *= ws.top_plain
        if not worst <= self.top_level_tol:  # (NaN projects too)
            q_next = self._project_top_level(q_next)
        ws.ff_q = q_next.copy()
        return q_next

    def _project_top_level(self, q: np.ndarray, tol: float = 1e-10) -> np.ndarray:
        """Gauss-Newton projection of q onto the level-0 equality tasks (second-order drift):
        ``min ||S (J dq + e)||^2 + 1e-10 ||dq||^2`` within the position limits, up to 3 times.
        The kinematics of the last check are those the next step starts from (cached)."""
        tasks = [t for t in self.levels[0] if t.equality]
        if not tasks:
            return q
        ws, pl, nv = self.workspace, self._position_limit, self.robot.nv
        for _ in range(3):
            ws.state.update(q)
            rows = [t.rows(ws.state) for t in tasks]
            J = np.vstack([a for a, _ in rows])
            e = -np.concatenate([b / t.gain for t, (_, b) in zip(tasks, rows)])  # S e
            if np.abs(e).max() < tol:
                break
            lo, hi = pl.compute_bounds(ws.state, 1.0)
            # minimum-norm correction first; the bounded QP only when it would leave the limits
            dqc = -J.T @ np.linalg.solve(J @ J.T + 1e-10 * np.eye(J.shape[0]), e)
            if np.any(dqc < lo) or np.any(dqc > hi):
                H = J.T @ J
                H[np.diag_indices(nv)] += 1e-10
                problem = QPProblem(H, J.T @ e, lb=lo, ub=hi)
                if ws.projector is None:
                    ws.projector = make_solver("daqp", problem, options={"primal_tol": 1e-9})
                else:
                    ws.projector.update(P=H, q=J.T @ e, lb=lo, ub=hi)
                res = ws.projector.solve()
                if not res.usable:
                    break
                dqc = res.x
            q = pin.integrate(self.robot.model, q, np.clip(dqc, lo, hi))
            if np.abs(e).max() < 1e-5:  # Gauss-Newton is quadratic: now ~1e-10, no re-check
                break
        return q

    def solve_velocity(self, q: np.ndarray, dt: float) -> tuple[np.ndarray, IKInfo]:
        """Joint velocity v (nv,) for a step of ``dt`` seconds from ``q``, and the report."""
        q_next, info = self.step(q, dt)
        return info.dq / dt, info

    def _solve(self, rows: list[LevelRows], lo: np.ndarray, hi: np.ndarray):
        """dq, per-level residuals (or None), relaxed flags (or None), ok, route."""
        ws = self.workspace
        if self.mode == "strict":
            res = solve_strict(rows, ws.hard, ws.qps, self.damping, self._metric, self.hierarchy, self.fast_path)
            self.fast_steps += res.route == "closed_form"
            # the pinned and cascade answers lie within the bounds: step() never writes into them
            return res.x if res.route in ("pinned", "cascade") else res.x.copy(), res.residuals, res.relaxed, res.ok, res.route
        if self.mode == "weighted":
            dq, ok = solve_weighted(rows, self.level_weights, ws.hard, ws.qps, self.damping, self._metric)
            return dq, None, None, ok, "weighted"
        dq, _ = solve_nullspace(rows, lo, hi, self.damping, self._weight_sqrt, self.priorities)
        return dq, None, None, True, "nullspace"

    def step(self, q: np.ndarray, dt: float) -> tuple[np.ndarray, IKInfo]:
        """One IK step from ``q`` (nq,) over ``dt`` seconds: ``(q_next (nq,), info)``.

        Raises:
            InputError: wrong shape or non-finite q, dt <= 0.
        Warns:
            JointLimitWarning: q outside the limits (it is clamped first).
        """
        t0 = time.perf_counter()
        if not (type(dt) is float or isinstance(dt, numbers.Real)) or not (dt > 0 and math.isfinite(dt)):
            raise InputError(f"IK.step: dt must be a positive number of seconds, got {dt!r}")
        q, clamped = self._check_q(q)
        ws = self.workspace
        ws.state.update(q)
        rows = self._rows()
        top = rows[0]
        lo, hi = self._bounds(dt)
        record = self._record(lo.copy(), hi.copy())
        hold = self.correct_top_level and top.n_eq > 0
        if hold:
            self._start_errors()
            # anticipate the remainder measured at the last step, when this step continues it
            if self._continuing:
                top.b -= ws.ff_next
        t1 = time.perf_counter()
        dq, residuals, relaxed, ok, route = self._solve(rows, lo, hi)
        t2 = time.perf_counter()
        if not math.isfinite(dq.sum()):  # solvers guard against this; never integrate NaN
            dq, ok = np.zeros_like(dq), False
        # solver tolerances (1e-9) must not push a joint past its limit (the pinned and
        # cascade routes return dq clipped already)
        if route not in ("pinned", "cascade") and np.logical_or.reduce((dq < lo) | (dq > hi)):
            np.minimum(np.maximum(dq, lo, out=dq), hi, out=dq)
            residuals = None
        q_next = pin.integrate(self.robot.model, q, dq)
        pl = self._position_limit
        q_next[pl.sel_q] = np.minimum(np.maximum(q_next[pl.sel_q], pl.q_lower), pl.q_upper)
        if hold:
            q_next = self._hold_top_level(q_next, dq, top, pinned=route == "pinned")
        if residuals is None:
            residuals = [lv.residual(dq) for lv in rows]
        active_in = ws.no_inequalities or tuple(tuple(np.flatnonzero(lv.G @ dq >= lv.h - 1e-8).tolist()) if lv.n_in else () for lv in rows)
        if relaxed is None or route == "daqp_hierarchical":
            relaxed = [lv.violation(dq) > 1e-7 for lv in rows]
        dq.flags.writeable = False
        info = IKInfo(tuple(residuals), tuple(relaxed), active_in, t2 - t1, time.perf_counter() - t0, ok, dq, clamped, route, record)
        return q_next, info

    def __repr__(self) -> str:
        sizes = [len(lv) for lv in self.levels]
        return f"IK({self.robot.name!r}, mode={self.mode!r}, solver={self.solver!r}, tasks per level {sizes})"
