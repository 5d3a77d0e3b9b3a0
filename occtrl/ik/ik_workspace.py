"""What an IK keeps between steps: kinematics, preallocated rows and bounds, persistent QPs."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..qp.hard_constraints import HardConstraints
from ..qp.hierarchy import HierarchyWorkspace
from ..qp.level_rows import LevelRows
from ..qp.solver import QPSolver
from ..robots.robot import Robot
from .frame_rows import COM, POSE, POSITION, FrameRows
from .robot_state import RobotState
from .tasks.task import Task


@dataclass(eq=False)
class RowSlot:
    """Where one task writes its rows: views of its level's buffers, and how.

    Attributes:
        task: the task.
        A, b: views (dim, nv), (dim,) of the level's equality (or inequality) rows.
        kind: 2 a unit-weight full-pose frame task, 1 a unit-weight position frame task, 3 a
            unit-weight centre-of-mass task (written together by :class:`FrameRows`), 0 any
            other task (its ``write_rows``).
        version: the task's ``weight_version`` when ``kind`` was decided.
        rows_version: the ``weight_version`` of constant rows already in A (-1: none).
        level: the level's index.
        row0: its first row in the stacked equality (or inequality) block.
    """

    task: Task
    A: np.ndarray
    b: np.ndarray
    kind: int
    version: int
    rows_version: int = -1
    level: int = 0
    row0: int = 0  # its first row in the stacked equality (or inequality) block


def slot_kind(task: Task) -> int:
    """The :class:`FrameRows` kind of a task (2 pose, 1 position, 3 centre of mass), else 0."""
    from .tasks import ComTask, FrameTask

    if isinstance(task, FrameTask) and task._plain:
        return POSITION if task._position_only else POSE
    if type(task) is ComTask and task._unit_weight:
        return COM
    return 0


@dataclass(eq=False)
class IKWorkspace:
    """Preallocated, typed state of one :class:`~occtrl.ik.IK` (rebuilt only on size changes).

    Attributes:
        state: kinematics of the current configuration (one pass per step).
        rows: per level, the linearised rows (resized when a level's row count changes).
        plans: per level, where each task writes (rebuilt with the rows).
        hard: the joint limits of the step as bounds on dq (arrays rewritten in place).
        qps: persistent QP solvers and buffers of the strict and weighted modes.
        projector: the bounded QP of the top-level projection (set up on first use).
        frames: the rows of the plain frame and CoM tasks of every level (one pass).
        generic: the other slots, level by level.
        lm_slots: the slots of tasks with Levenberg-Marquardt damping.
        ff_next: level-0 right-hand-side correction anticipating the held frames' second-order
            motion (rows of level 0), measured at the last step.
        ff_q: the configuration the last step returned (the correction applies from there).
        e_start, e_next: the level-0 equality errors at the start and the end of a step
            (``frames`` writes the end errors of the plain level-0 slots into ``e_next``).
        top_gains, top_plain: per level-0 row, its task's gain, and 1 for the rows of plain
            tasks (where the remainder is anticipated), else 0.
        top_slots, top_sizes: the level-0 equality slots, their ``(kind, rows)``.
    """

    state: RobotState
    rows: list[LevelRows]
    plans: list[list[RowSlot] | None]
    hard: HardConstraints
    qps: HierarchyWorkspace
    projector: QPSolver | None = None
    frames: FrameRows | None = None
    generic: list[RowSlot] = field(default_factory=list)
    lm_slots: list[RowSlot] = field(default_factory=list)
    frame_levels: tuple[bool, ...] = ()
    ff_next: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ff_q: np.ndarray | None = None
    e_start: np.ndarray = field(default_factory=lambda: np.zeros(0))
    e_next: np.ndarray = field(default_factory=lambda: np.zeros(0))
    top_gains: np.ndarray = field(default_factory=lambda: np.zeros(0))
    top_plain: np.ndarray = field(default_factory=lambda: np.zeros(0))
    top_gain1: bool = True
    top_generic: bool = False
    top_gain_list: list[float] = field(default_factory=list)
    top_sizes: list = field(default_factory=list)
    top_slots: list = field(default_factory=list)
    varying: list = field(default_factory=list)
    slots: list = field(default_factory=list)
    layout: tuple = ()
    tasks: list = field(default_factory=list)
    no_inequalities: tuple | None = None

    @classmethod
    def create(cls, robot: Robot, n_levels: int, solver: str, pinned_first: bool, box_first: bool = True) -> IKWorkspace:
        nv = robot.nv
        hard = HardConstraints.bounds(np.full(nv, -np.inf), np.full(nv, np.inf))
        return cls(RobotState(robot), [LevelRows.empty(nv) for _ in range(n_levels)], [None] * n_levels, hard,
                   HierarchyWorkspace(solver, options=solver_options(solver), pinned_first=pinned_first, equality_box=box_first))  # fmt: skip

    def plans_for(self, levels: list[list[Task]]) -> None:
        """Every level's slots for the tasks' current sizes and kinds (``prepare`` has been
        called): the rows are views of the hierarchy workspace's stacked block (see
        :meth:`~occtrl.qp.hierarchy.HierarchyWorkspace.level_rows`), the plain tasks written
        by one :class:`FrameRows`, the level-0 error buffers sized."""
        sizes = [(sum(t.dim for t in ts if t.equality), sum(t.dim for t in ts if not t.equality)) for ts in levels]
        self.rows = self.qps.level_rows(self.state.nv, sizes)  # the stack's own list (never changed here)
        for k, tasks in enumerate(levels):
            self.plans[k] = self._plan(k, tasks)
        self.slots = [sl for p in self.plans for sl in p]
        self.varying = [sl for sl in self.slots if not sl.task.fixed_dim]
        self.generic = [sl for sl in self.slots if not sl.kind]
        self.lm_slots = [sl for sl in self.slots if sl.task.lm_damping and sl.task.equality]
        self.frame_levels = tuple(any(sl.kind for sl in p) for p in self.plans)
        self.layout = tuple((sl.level, sl.task.equality, sl.row0, sl.row0 + sl.b.shape[0]) for sl in self.slots)
        self.tasks = [sl.task for sl in self.slots]
        self.no_inequalities = tuple(() for _ in self.plans) if not self.qps.stack.G.shape[0] else None
        for lv in self.rows:
            lv.damping = 0.0
        self._plan_top()

    def _plan_top(self) -> None:
        """The level-0 buffers (errors, gains, anticipated remainder) and the frame rows
        (whose level-0 slots write their end-of-step errors into ``e_next``)."""
        me = self.rows[0].n_eq
        if self.e_start.shape != (me,):
            self.ff_next, self.e_start, self.e_next = np.zeros(me), np.zeros(me), np.zeros(me)
            self.ff_q = None
        self.top_gains, self.top_plain = np.ones(me), np.zeros(me)
        self.top_slots = [sl for sl in self.plans[0] if sl.task.equality]
        self.top_sizes = [(sl.kind, sl.A.shape[0]) for sl in self.top_slots]
        self.top_generic = any(k == 0 for k, _ in self.top_sizes)
        self.top_gain_list = []  # gains not read yet (see IK._top_gains)
        errors, r = {}, 0
        for sl, (kind, m) in zip(self.top_slots, self.top_sizes):
            self.top_plain[r : r + m] = kind > 0
            errors[id(sl)] = (self.e_next[r : r + m], self.e_start[r : r + m])
            r += m
        self.frames = FrameRows(self.state, [(sl.kind, sl.task, sl.A, sl.b, *errors.get(id(sl), (None, None))) for sl in self.slots if sl.kind])

    def _plan(self, k: int, tasks: list[Task]) -> list[RowSlot]:
        """Level k's slots for the tasks' current sizes (``prepare`` has been called)."""
        lv, stack = self.rows[k], self.qps.stack
        slots, re, ri = [], 0, 0
        for t in tasks:
            m = t.dim
            if t.equality:
                slots.append(RowSlot(t, lv.A[re : re + m], lv.b[re : re + m], slot_kind(t), t.weight_version, level=k, row0=stack.eq[k] + re))
                re += m
            else:
                slots.append(RowSlot(t, lv.G[ri : ri + m], lv.h[ri : ri + m], 0, t.weight_version, level=k, row0=stack.ineq[k] + ri))
                ri += m
        return slots


def solver_options(solver: str) -> dict:
    """The IK's settings per solver: tight tolerances (a level's error enters the next level's
    pins) and, for ALM/ADMM solvers, no infeasibility test on the degenerate pinned QPs."""
    if solver == "daqp":
        return {"primal_tol": 1e-9}
    if solver == "proxqp":
        # pinned higher-level rows + active bounds make these problems degenerate: the
        # default infeasibility test (1e-4) fires on feasible ones
        return {"eps_abs": 1e-9, "eps_primal_inf": 1e-14, "eps_dual_inf": 1e-14, "max_iter": 10000}
    if solver == "osqp":
        # ADMM rarely reaches 1e-9 within its iteration budget on these degenerate QPs;
        # polishing (an active-set solve at the end) brings the answer to machine accuracy
        return {"eps_prim_inf": 1e-14, "eps_dual_inf": 1e-14, "max_iter": 4000}
    return {}
