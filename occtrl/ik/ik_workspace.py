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


@dataclass(eq=False)
class IKWorkspace:
    """Preallocated, typed state of one :class:`~occtrl.ik.IK` (rebuilt only on size changes).

    Attributes:
        state: kinematics of the current configuration (one pass per step).
        rows: per level, the linearised rows (resized when a level's row count changes).
        hard: the joint limits of the step as bounds on dq (arrays rewritten in place).
        qps: persistent QP solvers and buffers of the strict and weighted modes.
        projector: the bounded QP of the top-level projection (set up on first use).
        drift_data: Pinocchio data of the second-order motion estimate.
    """

    state: RobotState
    rows: list[LevelRows]
    hard: HardConstraints
    qps: HierarchyWorkspace
    projector: QPSolver | None = None
    drift_data: pin.Data | None = None
    zero_v: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @classmethod
    def create(cls, robot: Robot, n_levels: int, solver: str, pinned_first: bool) -> IKWorkspace:
        nv = robot.nv
        hard = HardConstraints.bounds(np.full(nv, -np.inf), np.full(nv, np.inf))
        return cls(RobotState(robot), [LevelRows.empty(nv) for _ in range(n_levels)], hard,
                   HierarchyWorkspace(solver, options=solver_options(solver), pinned_first=pinned_first),
                   drift_data=robot.model.createData(), zero_v=np.zeros(nv))  # fmt: skip

    def level_rows(self, k: int, me: int, mi: int) -> LevelRows:
        """Level k's rows sized (me, mi) (reallocated only when a size changes)."""
        lv = self.rows[k]
        if lv.n_eq != me or lv.n_in != mi:
            lv = self.rows[k] = LevelRows.empty(self.state.nv, me, mi)
        return lv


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
