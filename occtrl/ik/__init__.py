"""Prioritized whole-body inverse kinematics on Pinocchio models (chapter section 4.4).

Tasks give an error e(q) and its Jacobian; limits give hard bounds; :class:`IK` solves a
hierarchy of levels (strict, weighted or by nullspace projection, eq. 71-73)::

    feet = [FrameTask(robot, "left_foot"), FrameTask(robot, "right_foot")]   # held where they are
    hand = FrameTask(robot, "right_hand", mask="position"); hand.set_target(p)
    ik = IK(robot, levels=[feet + [SupportPolygonTask(robot)], [hand, ComTask(robot)], [PostureTask(robot)]])
    q, info = ik.step(q, dt)
"""

from .com_task import ComTask
from .contact_task import ContactTask
from .daqp_hierarchical import DaqpHierarchical
from .frame_orientation_task import FrameOrientationTask
from .frame_position_task import FramePositionTask
from .frame_task import FrameTask
from .ik import BACKENDS, IK, MODES
from .ik_info import IKInfo
from .joint_position_limit import JointPositionLimit
from .joint_velocity_limit import JointVelocityLimit
from .level_rows import LevelRows
from .limit import Limit
from .nullspace import damped_pinv_svd, generalized_projector, solve_nullspace
from .posture_task import PostureTask
from .qp_backend import QPBackend, make_backend
from .relative_frame_task import RelativeFrameTask
from .robot_state import RobotState
from .strict import solve_strict
from .support_polygon_task import SupportPolygonTask, convex_hull_2d
from .task import Task, weight_sqrt
from .weighted import solve_weighted

__all__ = [
    "BACKENDS",
    "IK",
    "MODES",
    "ComTask",
    "ContactTask",
    "DaqpHierarchical",
    "FrameOrientationTask",
    "FramePositionTask",
    "FrameTask",
    "IKInfo",
    "JointPositionLimit",
    "JointVelocityLimit",
    "LevelRows",
    "Limit",
    "PostureTask",
    "QPBackend",
    "RelativeFrameTask",
    "RobotState",
    "SupportPolygonTask",
    "Task",
    "convex_hull_2d",
    "damped_pinv_svd",
    "generalized_projector",
    "make_backend",
    "solve_nullspace",
    "solve_strict",
    "solve_weighted",
    "weight_sqrt",
]
