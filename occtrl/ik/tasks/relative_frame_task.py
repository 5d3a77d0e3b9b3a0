"""Pose of one frame relative to another (bimanual tasks)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from ...robots.robot import Robot
from ..robot_state import RobotState
from .frame_task import FrameTask, pose_drift, pose_error_jacobian


class RelativeFrameTask(FrameTask):
    """Pose of ``frame`` expressed in ``reference_frame``: T = T_ref^-1 T_frame.

    Error ``[p - p*, log3(R*^T R)]`` of that relative pose (position in the reference
    frame's axes). Its body Jacobian is ``J_frame - Ad(T^-1) J_ref`` (both LOCAL), so the
    task is blind to motions that move both frames together (a box held in two hands).
    Without a target, the relative pose of the first step is held.

    Args:
        robot: the robot.
        frame: the moving frame (``"left_hand"``).
        reference_frame: the frame it is measured in (``"right_hand"``).
        mask, weight, gain: as :class:`FrameTask`.
    """

    def __init__(self, robot: Robot, frame: str, reference_frame: str, mask: str | Any = "pose",
                 weight: float | np.ndarray = 1.0, gain: float = 1.0) -> None:
        super().__init__(robot, frame, mask, weight, gain)
        self.reference_frame = reference_frame
        self.reference_id = robot.frame_id(reference_frame)
        self.name = f"RelativeFrameTask({frame!r} in {reference_frame!r})"

    def _relative(self, state: RobotState):
        return state.placement(self.reference_id).actInv(state.placement(self.frame_id))

    _pose = _relative  # the target captured by FrameTask.prepare is the relative pose

    def _full(self, state: RobotState) -> tuple[np.ndarray, np.ndarray]:
        self.prepare(state)
        M = self._relative(state)
        J = state.local_jacobian(self.frame_id) - M.inverse().action @ state.local_jacobian(self.reference_id)
        return pose_error_jacobian(M.translation, M.rotation, J, self.p_target, self.R_target)

    def compute_drift(self, state: RobotState) -> np.ndarray:
        """Relative twist ``V = V_f - Ad(T^-1) V_r``; its derivative at zero joint acceleration
        is ``a_f - Ad(T^-1) a_r + V x (Ad(T^-1) V_r)`` (d/dt Ad(T^-1) = -ad(V) Ad(T^-1))."""
        self.prepare(state)
        M = self._relative(state)
        Minv = M.inverse()
        Vr = Minv.act(pin.Motion(state.frame_velocity(self.reference_id)))
        V = pin.Motion(state.frame_velocity(self.frame_id)) - Vr
        a = pin.Motion(state.frame_bias_acceleration(self.frame_id)) - Minv.act(pin.Motion(state.frame_bias_acceleration(self.reference_id)))
        a = a + V.cross(Vr)
        return pose_drift(M.rotation, self.R_target, V.vector, a.vector)[self._rows]
