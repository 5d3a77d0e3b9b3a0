"""Prioritized whole-body inverse kinematics on Pinocchio models (chapter section 4.4).

Laid out by role, as pink: :mod:`~occtrl.ik.tasks` (an error e(q), its Jacobian and its
drift J'v, one class per file), :mod:`~occtrl.ik.limits` (hard bounds on dq),
:mod:`~occtrl.ik.solvers` (strict, weighted, nullspace projection: plain functions; the
strict hierarchy runs on :mod:`occtrl.qp`), and :class:`IK`, the problem, with its
:class:`IKWorkspace` and per-step :class:`IKInfo`. The rows of the plain frame and
centre-of-mass tasks (unit weight, full position or pose) are written by one compiled pass
over Pinocchio's buffers (:class:`~occtrl.ik.frame_rows.FrameRows`; numpy without a compiler)::

    feet = [FrameTask(robot, "left_foot"), FrameTask(robot, "right_foot")]   # held where they are
    hand = FrameTask(robot, "right_hand", mask="position"); hand.set_target(p)
    ik = IK(robot, levels=[feet + [SupportPolygonTask(robot)], [hand, ComTask(robot)], [PostureTask(robot)]])
    q, info = ik.step(q, dt)
"""

from ..qp.level_rows import LevelRows
from .ik import IK, MODES, SOLVERS
from .ik_info import IKInfo
from .ik_workspace import IKWorkspace
from .limits import JointPositionLimit, JointVelocityLimit, Limit
from .robot_state import RobotState
from .solvers import HIERARCHIES, damped_pinv_svd, generalized_projector, solve_nullspace, solve_strict, solve_weighted
from .tasks import (
    ComTask,
    ContactTask,
    FrameOrientationTask,
    FramePositionTask,
    FrameTask,
    PostureTask,
    RelativeFrameTask,
    SupportPolygonTask,
    Task,
    convex_hull_2d,
    weight_sqrt,
)

__all__ = [
    "HIERARCHIES",
    "IK",
    "MODES",
    "SOLVERS",
    "ComTask",
    "ContactTask",
    "FrameOrientationTask",
    "FramePositionTask",
    "FrameTask",
    "IKInfo",
    "IKWorkspace",
    "JointPositionLimit",
    "JointVelocityLimit",
    "LevelRows",
    "Limit",
    "PostureTask",
    "RelativeFrameTask",
    "RobotState",
    "SupportPolygonTask",
    "Task",
    "convex_hull_2d",
    "damped_pinv_svd",
    "generalized_projector",
    "solve_nullspace",
    "solve_strict",
    "solve_weighted",
    "weight_sqrt",
]
