"""Whole-body inverse dynamics as a strict hierarchy of QPs (the dynamic twin of occtrl.ik).

The inverse dynamics is a problem (constants: robot, contacts, levels of tasks, limits,
formulation, solver; built once), a workspace
(:class:`~occtrl.inverse_dynamics.InverseDynamicsWorkspace`: the dynamics of the state,
preallocated rows per contact set, persistent QP solvers) and a result
(:class:`~occtrl.inverse_dynamics.InverseDynamicsInfo`, immutable) per step.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ..exceptions import InputError, UnknownNameError
from ..ik.ik_workspace import solver_options as ik_solver_options
from ..ik.limits import JointPositionLimit, JointVelocityLimit
from ..qp.hierarchy import HierarchyResult, HierarchyWorkspace, solve_hierarchy
from ..robots.joint_friction import JointFriction
from ..robots.robot import Robot
from .acceleration_task import AccelerationTask
from .dynamics_state import DynamicsState
from .formulation import Formulation, SingularContactError
from .full_formulation import FullFormulation
from .inverse_dynamics_info import InverseDynamicsInfo
from .inverse_dynamics_workspace import InverseDynamicsWorkspace
from .joint_acceleration_bounds import joint_acceleration_bounds
from .nullspace_formulation import NullspaceFormulation
from .pinned_closed_form import solve_pinned_closed_form
from .primal_cascade import solve_primal_cascade
from .reduced_formulation import ReducedFormulation
from .sole_contact import SoleContact
from .step_data import StepData

FORMULATIONS: dict[str, type[Formulation]] = {"nullspace": NullspaceFormulation, "reduced": ReducedFormulation, "full": FullFormulation}
#: QP solvers of the hierarchy (names of occtrl.qp), those measured to give the cascade's
#: answer on demanding Talos states (tests/test_inverse_dynamics.py): DAQP (~2 ms a cascade
#: here) and qpOASES (~55 ms). HiGHS missed by 4 N m once, OSQP failed most levels, ProxQP
#: once took 577 s on a degenerate pinned level (then bounded by iterations only; now by
#: time_limit too, occtrl.qp.backends.proxqp_solver).
SOLVERS = ("daqp", "qpoases")
#: largest share of a joint's effort its modelled Coulomb friction may take
COULOMB_SHARE = 0.5
#: a level whose residual exceeds this share of its right-hand side is taken as relaxed when
#: choosing the next step's route (the cascade's damping leaves ~1e-4 on achievable levels)
RELAXED_CLEARLY = 1e-3
#: while a higher level is relaxed, the routes that pin every level are still tried once in so many steps
PROBE_EVERY = 20
#: hard groups relaxed, in this order, when the hard constraints cannot all hold
RELAX_ORDER = ("joint_limits", "torque_limits")


def solver_options(solver: str) -> dict:
    """The hierarchy's settings per solver. The rows are in N, N m and rad/s², where 1e-8 is
    far below any physical effect; DAQP at 1e-9 (the IK's) declares the cascade's lower
    levels infeasible when their pins and the active cone or limit rows leave no freedom
    (pinned at an answer that holds those rows to 1e-9 only)."""
    if solver == "daqp":
        return {"primal_tol": 1e-8}
    return ik_solver_options(solver)


def _split_levels(levels) -> list[list[AccelerationTask]]:
    if isinstance(levels, AccelerationTask) or not levels:
        raise InputError("InverseDynamics: levels must be a non-empty list of lists of AccelerationTask")
    out = []
    for k, level in enumerate(levels):
        level = [level] if isinstance(level, AccelerationTask) else list(level)
        if not level:
            raise InputError(f"InverseDynamics: level {k} is empty")
        for t in level:
            if not isinstance(t, AccelerationTask):
                hint = " (wrap an occtrl.ik task in AccelerationTask(task, stiffness, damping))" if hasattr(t, "compute_error") else ""
                raise InputError(f"InverseDynamics: level {k} holds {type(t).__name__}, not an AccelerationTask{hint}")
        out.append(level)
    return out


class InverseDynamics:
    """Torque-level prioritized whole-body control of a floating-base Pinocchio robot.

    Each step reads the state (q, v), runs one Pinocchio pass (M, h, Jacobians, drifts),
    and solves, level by level and strictly (a lower level never changes what a higher one
    achieved), for the joint accelerations v̇, the contact wrenches f (6-D per active sole)
    and the torques τ, under constraints that hold at every level:

    - floating-base dynamics ``M(q) v̇ + h(q, v) = Sᵀ τ + J_cᵀ f``;
    - rigid sole contacts ``J_c v̇ + J̇_c v = -K_d V_c - K_p e_c`` (stabilization gains of
      each :class:`SoleContact`, zero by default);
    - each sole's contact wrench cone (friction pyramid, centre of pressure in the
      rectangle, yaw torque) and minimum normal force;
    - torque limits ``|τ| <= effort`` (URDF efforts; 0 for passive joints);
    - joint position and velocity limits in acceleration form
      (:func:`~occtrl.inverse_dynamics.joint_acceleration_bounds`).

    A level that cannot hold is solved in least squares and reported (``info.relaxed``);
    when the hard constraints themselves cannot all hold (a push too strong for the torque
    limits), the joint limits and then the torque limits are minimised in least squares
    above every level (``info.hard_relaxed``; torques clipped to the limits). A step never
    returns NaN: a failed solve returns the previous torques and says so.

    Args:
        robot: a floating-base robot (the plant's twin for a simulation).
        contacts: the soles (:class:`SoleContact`), all active at the start.
        levels: highest priority first, each a list of :class:`AccelerationTask`.
        formulation: variables of the QPs (when the closed form does not answer):
            ``"nullspace"`` (default: the equalities eliminated, 32 variables on Talos and
            no equality: measured 2.2x faster than (v̇, f) and 5x faster than (v̇, f, τ) in
            scripts/bench_wbc.py), ``"reduced"`` (v̇, f) or ``"full"`` (v̇, f, τ); the same
            answer. The closed form always runs on the nullspace formulation.
        solver: QP solver of the hierarchy (:data:`SOLVERS`).
        damping: weight on ``||v̇||²`` at every level (Tikhonov; units of the task rows²
            per (rad/s²)²): bounded accelerations in directions no task fixes.
        wrench_damping: weight on the internal contact wrenches (N⁻², torques scaled by
            ``torque_length``): how the load is shared between feet (least norm).
        torque_length: metres that make a torque comparable to a force in that norm.
        limit_horizon: seconds over which the joint limits are kept in acceleration form.
        effort_limit: (na,) torque limits (N m); default the URDF's.
        joint_friction: add the URDF's joint damping ``D v`` and Coulomb friction
            ``F tanh(v / friction_velocity)`` (``<dynamics damping friction>``, which MuJoCo's
            plant applies too; F capped at :data:`COULOMB_SHARE` of the effort) to the
            nonlinear effects h: :attr:`friction`, the
            :class:`~occtrl.robots.JointFriction` that the physical loop uses too. Measured on the MuJoCo Talos: a hand tracking a 5 cm circle
            at 0.5 Hz (K_p = 400) errs by 5.4 mm RMS without, 3.6 mm with the damping only,
            1.0 mm with both.
        friction_velocity: rad/s (> 0) over which the Coulomb friction is smoothed: its
            slope F / friction_velocity is a negative damping near rest; at 0.01-0.05 rad/s
            the arms chatter and the soles creep (30 um in 3 s), at 0.1 they hold (3 um).
        fast_path: first try the closed form of the pinned route (exact when the higher
            levels are achievable: :func:`solve_pinned_closed_form`; skipped for a few steps
            after a step with a relaxed higher level), then the QPs of
            :func:`occtrl.qp.solve_hierarchy` (rescued by :func:`solve_primal_cascade` when a
            lower level's QP fails). Measured on pushed Talos states: the QP cascade 1.3 ms
            a step, the primal cascade after the relaxed levels' QPs 3.3 ms (Python active
            set), so the latter only rescues; since the cascade solves a degenerate level
            on the face of the higher levels' optimal set (occtrl.qp.active_face) it was
            needed on none of 1000 pushed steps (127 before; scripts/bench_wbc.py states).
        feasibility_tol: a level whose residual exceeds ``feasibility_tol (1 + |b|)`` is
            reported relaxed.

    Raises:
        InputError, UnknownNameError: a fixed-base robot, bad levels, contacts or options.
    """

    def __init__(
        self,
        robot: Robot,
        contacts: Sequence[SoleContact],
        levels: Sequence[Sequence[AccelerationTask]],
        formulation: str = "nullspace",
        solver: str = "daqp",
        damping: float = 1e-6,
        wrench_damping: float = 1e-6,
        torque_length: float = 0.1,
        limit_horizon: float = 0.1,
        effort_limit: np.ndarray | None = None,
        joint_friction: bool = True,
        friction_velocity: float = 0.1,
        fast_path: bool = True,
        feasibility_tol: float = 1e-6,
    ) -> None:
        if not robot.floating_base:
            raise InputError(f"InverseDynamics: {robot.name} has no free-flyer root (floating base needed)")
        if formulation not in FORMULATIONS:
            raise UnknownNameError("inverse-dynamics formulation", formulation, FORMULATIONS)
        if solver not in SOLVERS:
            raise UnknownNameError("inverse-dynamics solver", solver, SOLVERS)
        for key, value in dict(damping=damping, wrench_damping=wrench_damping, torque_length=torque_length,
                               limit_horizon=limit_horizon, feasibility_tol=feasibility_tol, friction_velocity=friction_velocity).items():  # fmt: skip
            if not (np.isfinite(value) and value > 0):
                raise InputError(f"InverseDynamics: {key} must be > 0, got {value!r}")
        self.robot = robot
        self.contacts = tuple(contacts)
        for c in self.contacts:
            if not isinstance(c, SoleContact):
                raise InputError(f"InverseDynamics: contacts must be SoleContact, got {type(c).__name__}")
        names = [c.name for c in self.contacts]
        if len(set(names)) != len(names):
            raise InputError(f"InverseDynamics: contact names must be unique, got {names}")
        self._contact_ids = [robot.frame_id(c.frame) for c in self.contacts]
        self._contact_names = tuple(names)
        self.levels = _split_levels(levels)
        self.formulation, self.solver = formulation, solver
        self.damping, self.wrench_damping, self.torque_length = float(damping), float(wrench_damping), float(torque_length)
        self.limit_horizon, self.fast_path, self.feasibility_tol = float(limit_horizon), bool(fast_path), float(feasibility_tol)
        na = robot.nv - 6
        effort = np.array(robot.model.effortLimit[6:] if effort_limit is None else effort_limit, dtype=float)
        if effort.shape != (na,) or np.isnan(effort).any():
            raise InputError(f"InverseDynamics: effort_limit must have shape ({na},), got {effort.shape}")
        effort[~(effort > 0)] = 0.0  # (the plant applies no torque there either)
        effort.setflags(write=False)
        self.effort_limit = effort
        self._neg_effort = -effort
        self.joint_friction, self.friction_velocity = bool(joint_friction), float(friction_velocity)
        # the Coulomb term at most half the effort: a joint whose friction is as large as its
        # actuator (Talos's grippers: 1 N m each) keeps authority for its tasks (else the hard
        # rows of such a joint cannot hold and the step relaxes them, measured)
        self.friction = JointFriction(robot, lookahead=0.0, band=self.friction_velocity, saturation="tanh",
                                      coulomb_limit=COULOMB_SHARE * self.effort_limit)  # fmt: skip
        self._position_limit, self._velocity_limit = JointPositionLimit(robot), JointVelocityLimit(robot)
        lo, hi = self._position_limit.idx_v, np.flatnonzero(np.isfinite(robot.velocity_limit))
        self._limited = np.union1d(lo, hi)
        self.active = [True] * len(self.contacts)
        options = solver_options(solver)
        self.workspace = InverseDynamicsWorkspace(DynamicsState(robot), HierarchyWorkspace(solver, options=options),
                                                  HierarchyWorkspace(solver, options=options, pinned_first=False),
                                                  HierarchyWorkspace(solver, options=options), [None] * len(self.contacts), np.zeros(na))  # fmt: skip
        self.info: InverseDynamicsInfo | None = None

    # ------------------------------------------------------------------ contacts
    def set_contact(self, name: str, active: bool) -> None:
        """Switch a contact on (its pose is held from the next step) or off (its wrench is zero)."""
        names = [c.name for c in self.contacts]
        if name not in names:
            raise UnknownNameError("contact", name, names)
        i = names.index(name)
        if bool(active) and not self.active[i]:
            self.workspace.contact_poses[i] = None
        self.active[i] = bool(active)

    def _build(self, active: tuple[bool, ...]) -> tuple[StepData, Formulation, Formulation]:
        """Buffers and formulations of a contact set: the closed form's (nullspace) and the QPs'."""
        nv = self.robot.nv
        on = [c for c, a in zip(self.contacts, active) if a]
        nf = 6 * len(on)
        mc = 17 * len(on)
        cone = np.zeros((mc, nf))
        cone_l, cone_u = np.full(mc, -np.inf), np.zeros(mc)
        for k, c in enumerate(on):
            cone[17 * k : 17 * k + 16, 6 * k : 6 * k + 6] = c.cone
            cone[17 * k + 16, 6 * k + 2] = 1.0  # f_z >= min_normal_force
            cone_l[17 * k + 16], cone_u[17 * k + 16] = c.min_normal_force, np.inf
        dims = [sum(t.dim for t in level) for level in self.levels]
        data = StepData(np.zeros((nv, nv)), np.zeros(nv), np.zeros((nf, nv)), np.zeros(nf), [np.zeros((m, nv)) for m in dims],
                        [np.zeros(m) for m in dims], np.zeros(nv), np.zeros(nv), self.effort_limit)  # fmt: skip
        args = (nv, cone, cone_l, cone_u, dims, self._limited, self.torque_length, self.wrench_damping / self.damping)
        qp_form = FORMULATIONS[self.formulation](*args)
        fast_form = qp_form if isinstance(qp_form, NullspaceFormulation) else NullspaceFormulation(*args)
        return data, fast_form, qp_form

    # ------------------------------------------------------------------ step
    def _check(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        nq, nv = self.robot.nq, self.robot.nv
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        if q.shape != (nq,) or v.shape != (nv,):
            raise InputError(f"InverseDynamics.step: q and v must have shapes ({nq},) and ({nv},), got {q.shape} and {v.shape}")
        if not (np.isfinite(q).all() and np.isfinite(v).all()):
            raise InputError("InverseDynamics.step: q or v has non-finite entries")
        return q, v

    def _fill(self, d: StepData) -> tuple[tuple[float, ...], ...]:
        """The step's data from the state: dynamics, contacts, tasks, joint bounds."""
        ws = self.workspace
        st = ws.state
        d.M = st.M
        d.h[:] = st.h
        if self.joint_friction:
            d.h[6:] += self.friction.torque(st.v)
        r = 0
        for i, (c, fid) in enumerate(zip(self.contacts, self._contact_ids)):
            if not self.active[i]:
                continue
            d.Jc[r : r + 6] = st.local_jacobian(fid)
            a = d.ac[r : r + 6]
            np.negative(st.frame_bias_acceleration(fid), out=a)
            if c.damping:
                a -= c.damping * st.frame_velocity(fid)
            if c.stiffness:
                if ws.contact_poses[i] is None:
                    ws.contact_poses[i] = st.placement(fid).copy()
                a -= c.stiffness * pin.log6(ws.contact_poses[i].actInv(st.placement(fid))).vector
            r += 6
        errors = []
        for k, level in enumerate(self.levels):
            A, b = d.task_A[k], d.task_b[k]
            r, errs = 0, []
            for t in level:
                Ak, bk, e = t.rows(st)
                m = bk.shape[0]
                A[r : r + m] = Ak
                b[r : r + m] = bk
                errs.append(e)
                r += m
            errors.append(tuple(errs))
        d.lo, d.hi = joint_acceleration_bounds(st, self._position_limit, self._velocity_limit, self.limit_horizon)
        return tuple(errors)

    def _solve(self, d: StepData, fast: Formulation, form: Formulation) -> tuple[HierarchyResult, tuple[str, ...], Formulation]:
        """The hierarchy: the closed form on the nullspace formulation, else the QPs of
        occtrl.qp on the chosen formulation (the primal cascade when one of their lower
        levels fails), relaxing hard groups when they cannot all hold."""
        ws = self.workspace
        # a higher level clearly relaxed at the last step is most likely relaxed again: then
        # skip the routes that pin every higher level (closed form, pinned QP), which would
        # fail, but for one step in PROBE_EVERY
        ws.probe = (ws.probe + 1) % PROBE_EVERY
        pin_all = not ws.last_relaxed_above or ws.probe == 0
        if self.fast_path and pin_all:
            fast.assemble(d)
            res, ws.working_set = solve_pinned_closed_form(fast.levels, fast.hard, self.damping, fast.metric, working_set=ws.working_set)
            if res is not None:
                return res, (), fast
        elif form is fast:
            fast.assemble(d)
        if form is not fast:
            form.assemble(d)
        ws.qps.pinned_first = pin_all
        res = solve_hierarchy(form.levels, form.hard, ws.qps, self.damping, form.metric)
        if res.ok:
            return res, (), form
        if res.status != "infeasible":  # a lower level's QP failed (pins at a degenerate vertex)
            return self._rescue(form.levels, form.hard, form, res), (), form
        for k in range(1, len(RELAX_ORDER) + 1):
            names = RELAX_ORDER[:k]
            kept, soft = form.softened(names)
            alt = solve_hierarchy([soft, *form.levels], kept, ws.fallback_qps, self.damping, form.metric)
            if alt.status != "infeasible":
                alt = alt if alt.ok else self._rescue([soft, *form.levels], kept, form, alt)
                if alt.ok:
                    return HierarchyResult(alt.x, alt.residuals[1:], alt.relaxed[1:], alt.status, alt.route, alt.iterations, alt.solve_time), names, form
        return res, (), form

    def _rescue(self, levels: list, hard, form: Formulation, res: HierarchyResult) -> HierarchyResult:
        """A cascade whose lower level failed: the primal cascade (nullspace formulation),
        else the higher levels' answer (``"inaccurate"``) when it satisfies the hard rows."""
        alt = solve_primal_cascade(levels, hard, self.workspace.top_qps, self.damping, form.metric)
        if alt is not None:
            return alt
        bound = np.abs(hard.u[np.isfinite(hard.u)]).max(initial=0.0)
        if hard.violation(res.x) <= 1e-6 * (1.0 + bound):
            return HierarchyResult(res.x, res.residuals, res.relaxed, "inaccurate", res.route, res.iterations, res.solve_time)
        return res

    def step(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, InverseDynamicsInfo]:
        """Torques (na,) for the state (q (nq,), v (nv,)), and the step's report.

        Raises:
            InputError: wrong shapes or non-finite entries.
        """
        t0 = time.perf_counter()
        q, v = self._check(q, v)
        ws = self.workspace
        ws.state.update(q, v)
        active = tuple(self.active)
        d, fast, form = ws.step(active, self._build)
        errors = self._fill(d)
        t1 = time.perf_counter()
        try:
            res, hard_relaxed, form = self._solve(d, fast, form)
        except SingularContactError:
            res, hard_relaxed = None, ()
        t2 = time.perf_counter()
        return self._report(d, form, res, hard_relaxed, errors, active, t0, t2 - t1)

    def _report(self, d, form, res, hard_relaxed, errors, active, t0, solve_time) -> tuple[np.ndarray, InverseDynamicsInfo]:
        ws, nv = self.workspace, self.robot.nv
        L = len(self.levels)
        if res is not None and res.ok and np.isfinite(res.x).all():
            dv, f, tau = form.recover(res.x)
            status = "relaxed_hard" if hard_relaxed else res.status
            # within the solver's tolerance at an active limit (1e-8), or beyond it when the
            # torque limits were relaxed: the plant gets no more than the limits either way
            tau = np.minimum(np.maximum(tau, self._neg_effort), self.effort_limit)
            residual = d.M @ dv
            residual += d.h
            residual -= d.Jc.T @ f
            residual[6:] -= tau
            dyn = float(np.abs(residual).max())
            residuals, route = res.residuals, res.route
            tol = self.feasibility_tol
            relaxed = tuple(bool(rx or rs > tol * (1.0 + math.sqrt(b @ b))) for rx, rs, b in zip(res.relaxed, residuals, d.task_b))
        else:
            tau, dv, f = ws.last_tau.copy(), np.zeros(nv), np.zeros(form.nf)
            status, route, dyn = "failed", "failed", float("nan")
            residuals, relaxed = (float("nan"),) * L, (True,) * L
        n_c = len(self.contacts)
        local, world = np.zeros((n_c, 6)), np.zeros((n_c, 6))
        r = 0
        data = ws.state.data
        for i, fid in enumerate(self._contact_ids):
            if active[i]:
                local[i] = f[r : r + 6]
                world[i] = (data.oMf[fid].rotation @ f[r : r + 6].reshape(2, 3).T).T.ravel()  # force, torque rotated
                r += 6
        for a in (tau, dv, local, world):
            a.flags.writeable = False
        ws.last_tau = tau
        ws.last_relaxed_above = route != "failed" and any(
            rs > RELAXED_CLEARLY * (1.0 + math.sqrt(b @ b)) for rs, b in zip(residuals[:-1], d.task_b))  # fmt: skip
        info = InverseDynamicsInfo(tau, dv, world, local, self._contact_names, active, tuple(residuals), errors, relaxed, hard_relaxed, dyn,
                                   status, route, solve_time, time.perf_counter() - t0)  # fmt: skip
        return tau, info

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        """The controller convention of :func:`occtrl.sim.run`: ``tau = controller(t, x)``
        with ``x = [q, v]``; the step's report is kept in ``self.info``."""
        nq = self.robot.nq
        tau, self.info = self.step(x[:nq], x[nq:])
        return tau

    def __repr__(self) -> str:
        sizes = [len(lv) for lv in self.levels]
        return (f"InverseDynamics({self.robot.name!r}, contacts={[c.name for c in self.contacts]}, formulation={self.formulation!r}, "
                f"solver={self.solver!r}, tasks per level {sizes})")  # fmt: skip
