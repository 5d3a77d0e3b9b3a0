"""Joint posture (regularisation towards a reference configuration)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..._validation import as_array
from ...exceptions import InputError
from ...robots.robot import Robot
from ..robot_state import RobotState
from .task import Task


class PostureTask(Task):
    """Drive the joints (not the free-flyer) to a reference configuration.

    e = difference(q*, q) restricted to the actuated joints (rad); J = [0 | I].

    Args:
        robot: the robot.
        target: reference configuration (nq,), default ``robot.q0``.
        weight, gain: as :class:`Task` (weight (dim,) per joint, dim = nv - 6 for a
            free-flyer robot).
    """

    fixed_dim = True  # its number of rows never changes

    def __init__(self, robot: Robot, target: np.ndarray | None = None, weight: float | np.ndarray = 1.0,
                 gain: float = 1.0) -> None:
        super().__init__(weight, gain)
        self.model = robot.model
        self._start = 6 if robot.floating_base else 0
        self._J = np.eye(robot.nv)[self._start:]
        self._SJ: np.ndarray | None = None
        self._SJ_version = -1
        self.set_target(robot.q0 if target is None else target)

    @property
    def dim(self) -> int:
        return self.model.nv - self._start

    def set_target(self, target: np.ndarray) -> None:
        """New reference configuration (nq,)."""
        q = as_array(target, "PostureTask: target")
        if q.shape != (self.model.nq,):
            raise InputError(f"PostureTask: target must have shape ({self.model.nq},), got {q.shape}")
        if not np.all(np.isfinite(q)):
            raise InputError("PostureTask: target has non-finite entries")
        self.target = q

    def compute_error(self, state: RobotState) -> np.ndarray:
        return pin.difference(self.model, self.target, state.q)[self._start:]

    def compute_jacobian(self, state: RobotState) -> np.ndarray:
        return self._J

    def write_rows(self, state: RobotState, A: np.ndarray, b: np.ndarray) -> None:
        # the rows S [0 | I] are constant: rebuilt only when the weight changes
        if self._SJ is None or self._SJ_version != self.weight_version:
            self._SJ = self._J if self._unit_weight else self.weight_sqrt @ self._J
            self._SJ_version = self.weight_version
        A[...] = self._SJ
        self.write_rhs(state, b)

    #: the rows S [0 | I] do not depend on q: a caller that keeps its buffer may write only b
    constant_rows = True

    def write_rhs(self, state: RobotState, b: np.ndarray) -> None:
        """Only the right-hand side ``b`` of :meth:`write_rows` (the rows are constant)."""
        e = pin.difference(self.model, self.target, state.q)[self._start :]
        if self._unit_weight:
            np.multiply(e, -self.gain, out=b)
        else:
            np.matmul(self.weight_sqrt, e, out=b)
            b *= -self.gain

    def compute_drift(self, state: RobotState) -> np.ndarray:
        """Zero: the error is linear in the joint coordinates."""
        return np.zeros(self.dim)
