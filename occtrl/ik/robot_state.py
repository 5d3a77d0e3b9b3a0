"""Kinematics of one configuration (and velocity), computed once per step and shared by every task."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..exceptions import InputError
from ..robots.robot import Robot


class RobotState:
    """Forward kinematics and joint Jacobians of ``robot`` at one configuration.

    One ``update(q)`` per IK step runs ``computeJointJacobians`` and
    ``updateFramePlacements``; tasks then read frame Jacobians from the same buffers
    (``getFrameJacobian``), so a step costs one kinematics pass however many tasks read it.
    The centre-of-mass Jacobian is computed on first request in a step (from the joint
    Jacobians already there). With a velocity, ``update(q, v)`` also runs
    ``forwardKinematics(q, v, 0)``: frame velocities and the accelerations at zero joint
    acceleration, from which the tasks' drift terms ``J'v`` are read.

    Args:
        robot: the robot; the state owns its own ``pinocchio.Data``.

    Attributes:
        q: configuration (nq,) of the last ``update`` (a read-only copy).
        v: velocity (nv,) of the last ``update`` (None when none was given).
        model, data: Pinocchio model and this state's data buffer.
    """

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.q = np.array(robot.q0, dtype=float)
        self.v: np.ndarray | None = None
        self._zero_a = np.zeros(robot.model.nv)
        self._com_ready = False
        self._acom: np.ndarray | None = None
        self._com_data: pin.Data | None = None
        self._jacobians: dict[int, np.ndarray] = {}
        self.step = 0  # number of updates so far

    def update(self, q: np.ndarray, v: np.ndarray | None = None) -> None:
        """Recompute kinematics at ``q`` (nq,) and, when given, velocity ``v`` (nv,) (nothing
        to do when both are the current ones)."""
        if self.step and q.shape == self.q.shape and q.tobytes() == self.q.tobytes() and (
                v is None if self.v is None else (v is not None and np.array_equal(v, self.v))):  # fmt: skip
            return
        q = np.array(q, dtype=float)  # our own copy: a caller may edit its array in place later
        q.flags.writeable = False
        self.q = q
        self.v = None if v is None else np.array(v, dtype=float)
        if v is not None:
            pin.forwardKinematics(self.model, self.data, q, self.v, self._zero_a)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        self._com_ready = False
        self._acom = None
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

    # ------------------------------------------------------------------ velocity level
    def _need_velocity(self) -> None:
        if self.v is None:
            raise InputError("RobotState: velocity terms need a velocity; call update(q, v)")

    def frame_velocity(self, frame_id: int) -> np.ndarray:
        """Twist (6,) [v; w] of a frame in its LOCAL coordinates (m/s, rad/s)."""
        self._need_velocity()
        return pin.getFrameVelocity(self.model, self.data, frame_id, pin.LOCAL).vector

    def frame_bias_acceleration(self, frame_id: int) -> np.ndarray:
        """Spatial acceleration (6,) [dv; dw] of a frame in LOCAL coordinates at zero joint
        acceleration: ``J'_local v`` (m/s^2, rad/s^2)."""
        self._need_velocity()
        return pin.getFrameAcceleration(self.model, self.data, frame_id, pin.LOCAL).vector

    def com_drift(self) -> np.ndarray:
        """Centre-of-mass acceleration (3,) at zero joint acceleration, ``J'_com v`` (m/s^2)."""
        self._need_velocity()
        if self._acom is None:
            if self._com_data is None:  # centerOfMass(q, v, a) reruns the kinematics: not in ours
                self._com_data = self.model.createData()
            pin.centerOfMass(self.model, self._com_data, self.q, self.v, self._zero_a)
            self._acom = self._com_data.acom[0].copy()
        return self._acom
