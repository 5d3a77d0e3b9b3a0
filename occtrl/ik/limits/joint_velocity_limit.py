"""Joint-velocity limits as bounds on the displacement of one step."""

from __future__ import annotations

import numpy as np

from ..._validation import as_array, check_real
from ...exceptions import InputError
from ...robots.robot import Robot
from ..robot_state import RobotState
from .limit import Limit


class JointVelocityLimit(Limit):
    """``|dq| <= v_max dt`` per joint (``robot.velocity_limit``, rad/s or m/s).

    Args:
        robot: the robot.
        velocity_limit: override (nv,) in rad/s (``inf`` = unbounded); default the URDF's.
        scale: multiplies the limits (e.g. 0.5 for a cautious motion).
    """

    def __init__(self, robot: Robot, velocity_limit: np.ndarray | None = None, scale: float = 1.0) -> None:
        v = robot.velocity_limit if velocity_limit is None else as_array(velocity_limit, "JointVelocityLimit: velocity_limit")
        if v.shape != (robot.nv,):
            raise InputError(f"JointVelocityLimit: velocity_limit must have shape ({robot.nv},), got {v.shape}")
        if (v <= 0).any() or np.isnan(v).any():
            raise InputError("JointVelocityLimit: velocity limits must be > 0")
        self.velocity_limit = check_real(scale, "JointVelocityLimit: scale", strict=True) * v
        self._dt, self._d = None, None

    def compute_bounds(self, state: RobotState, dt: float) -> tuple[np.ndarray, np.ndarray]:
        d = self.velocity_limit * dt
        return -d, d.copy()

    def write_bounds(self, state: RobotState, dt: float, lower: np.ndarray, upper: np.ndarray) -> None:
        if dt != self._dt:  # the bounds of a step depend on dt only
            self._dt, self._d = dt, self.velocity_limit * dt
            self._neg_d = -self._d
        np.minimum(upper, self._d, out=upper)
        np.maximum(lower, self._neg_d, out=lower)
