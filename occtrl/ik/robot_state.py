"""Kinematics of one configuration, computed once per IK step and shared by every task."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..robots.robot import Robot


class RobotState:
    """Forward kinematics and joint Jacobians of ``robot`` at one configuration.

    One ``update(q)`` per IK step runs ``computeJointJacobians`` and
    ``updateFramePlacements``; tasks then read frame Jacobians from the same buffers
    (``getFrameJacobian``), so a step costs one kinematics pass however many tasks read it.
    The centre-of-mass Jacobian is computed on first request in a step (from the joint
    Jacobians already there).

    Args:
        robot: the robot; the state owns its own ``pinocchio.Data``.

    Attributes:
        q: configuration (nq,) of the last ``update`` (read-only view).
        model, data: Pinocchio model and this state's data buffer.
    """

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.q = np.array(robot.q0, dtype=float)
        self._com_ready = False
        self._jacobians: dict[int, np.ndarray] = {}
        self.step = 0  # number of updates so far

    def update(self, q: np.ndarray) -> None:
        """Recompute kinematics at ``q`` (nq,) (nothing to do when q is the current one)."""
        if self.step and q.shape == self.q.shape and np.array_equal(q, self.q):
            return
        self.q = q
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        self._com_ready = False
        self._jacobians.clear()
        self.step += 1

    @property
    def nv(self) -> int:
        return self.model.nv

    def placement(self, frame_id: int) -> pin.SE3:
        """World placement of a frame (no copy: do not keep it across updates)."""
        return self.data.oMf[frame_id]

    def local_jacobian(self, frame_id: int) -> np.ndarray:
        """Frame Jacobian (6, nv) in the frame's LOCAL coordinates [v; w], cached per step."""
        J = self._jacobians.get(frame_id)
        if J is None:
            J = pin.getFrameJacobian(self.model, self.data, frame_id, pin.LOCAL)
            self._jacobians[frame_id] = J
        return J

    def com(self) -> np.ndarray:
        """Centre of mass (3,) in metres."""
        self._ensure_com()
        return self.data.com[0]

    def com_jacobian(self) -> np.ndarray:
        """Centre-of-mass Jacobian (3, nv)."""
        self._ensure_com()
        return self.data.Jcom

    def _ensure_com(self) -> None:
        if not self._com_ready:
            # uses the joint Jacobians of computeJointJacobians: no second kinematics pass
            pin.jacobianCenterOfMass(self.model, self.data, True)
            self._com_ready = True
