"""What an IK keeps between steps: kinematics, preallocated rows and bounds, persistent QPs."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..qp.hard_constraints import HardConstraints
from ..qp.hierarchy import HierarchyWorkspace
from ..qp.level_rows import LevelRows
from ..qp.solver import QPSolver
from ..robots.robot import Robot
from .robot_state import RobotState
from .tasks.task import Task


@dataclass(eq=False)
class RowSlot:
    """Where one task writes its rows: views of its level's buffers, and how.

    Attributes:
        task: the task.
        A, b: views (dim, nv), (dim,) of the level's equality (or inequality) rows.
        kind: 2 a unit-weight full-pose frame task, 1 a unit-weight position frame task (both
            written inline by the IK), 0 any other task (its ``write_rows``).
        version: the task's ``weight_version`` when ``kind`` was decided.
    """

    task: Task
    A: np.ndarray
    b: np.ndarray
    kind: int
    version: int


def slot_kind(task: Task) -> int:
    """2 / 1 for the frame tasks the IK writes inline (pose / position), else 0."""
    from .tasks import FrameTask

    if isinstance(task, FrameTask) and task._plain:
        return 1 if task._position_only else 2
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
        drift_data: Pinocchio data of the second-order motion estimate.
        ff_next: level-0 right-hand-side correction anticipating the held frames' second-order
            motion (rows of level 0), measured at the last step.
        ff_q: the configuration the last step returned (the correction applies from there).
        e_start, e_next: the level-0 equality errors at the start and the end of a step.
        top_gains, top_plain: per level-0 row, its task's gain, and 1 for unit-weight frame
            rows (where the remainder is anticipated), else 0.
    """

    state: RobotState
    rows: list[LevelRows]
    plans: list[list[RowSlot] | None]
    hard: HardConstraints
    qps: HierarchyWorkspace
    projector: QPSolver | None = None
    drift_data: pin.Data | None = None
    zero_v: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ff_next: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ff_q: np.ndarray | None = None
    e_start: np.ndarray = field(default_factory=lambda: np.zeros(0))
    e_next: np.ndarray = field(default_factory=lambda: np.zeros(0))
    top_gains: np.ndarray = field(default_factory=lambda: np.zeros(0))
    top_plain: np.ndarray = field(default_factory=lambda: np.zeros(0))
    top_gain1: bool = True
    top_generic: bool = False
    top_signature: tuple = ()
    top_sizes: list = field(default_factory=list)

    @classmethod
    def create(cls, robot: Robot, n_levels: int, solver: str, pinned_first: bool) -> IKWorkspace:
        nv = robot.nv
        hard = HardConstraints.bounds(np.full(nv, -np.inf), np.full(nv, np.inf))
        return cls(RobotState(robot), [LevelRows.empty(nv) for _ in range(n_levels)], [None] * n_levels, hard,
                   HierarchyWorkspace(solver, options=solver_options(solver), pinned_first=pinned_first),
                   drift_data=robot.model.createData(), zero_v=np.zeros(nv))  # fmt: skip

    def prepare_top(self, me: int) -> None:
        """Size the level-0 buffers for ``me`` equality rows (kept while the size holds)."""
        if self.e_start.shape != (me,):
            self.ff_next, self.e_start, self.e_next = np.zeros(me), np.zeros(me), np.zeros(me)
            self.top_gains, self.top_plain = np.ones(me), np.zeros(me)
            self.ff_q = None
            self.top_signature = ()

    def level_rows(self, k: int, me: int, mi: int) -> LevelRows:
        """Level k's rows sized (me, mi) (reallocated only when a size changes)."""
        lv = self.rows[k]
        if lv.n_eq != me or lv.n_in != mi:
            lv = self.rows[k] = LevelRows.empty(self.state.nv, me, mi)
        return lv

    def plan(self, k: int, tasks: list[Task]) -> list[RowSlot]:
        """Level k's slots for the tasks' current sizes (``prepare`` has been called)."""
        me = sum(t.dim for t in tasks if t.equality)
        mi = sum(t.dim for t in tasks if not t.equality)
        lv = self.level_rows(k, me, mi)
        slots, re, ri = [], 0, 0
        for t in tasks:
            m = t.dim
            if t.equality:
                slots.append(RowSlot(t, lv.A[re : re + m], lv.b[re : re + m], slot_kind(t), t.weight_version))
                re += m
            else:
                slots.append(RowSlot(t, lv.G[ri : ri + m], lv.h[ri : ri + m], 0, t.weight_version))
                ri += m
        self.plans[k] = slots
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
