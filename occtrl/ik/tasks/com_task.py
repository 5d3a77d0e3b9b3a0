"""Centre of mass position."""

from __future__ import annotations

from typing import Any

import numpy as np

from ...exceptions import InputError
from ...robots.robot import Robot
from ..robot_state import RobotState
from ._targets import as_position
from .task import Task


class ComTask(Task):
    """Drive the centre of mass to a target: e = c - c* (m, world axes).

    Without a target, the centre of mass of the first step is held.

    Args:
        robot: the robot.
        target: optional (3,) position (m).
        mask: three 0/1 flags over [x, y, z] (``(1, 1, 0)``: ground projection only).
        weight, gain, lm_damping: as :class:`Task`.
    """

    fixed_dim = True  # its number of rows never changes

    def __init__(self, robot: Robot, target: np.ndarray | None = None, mask: Any = (1, 1, 1),
                 weight: float | np.ndarray = 1.0, gain: float = 1.0, lm_damping: float = 0.0) -> None:
        super().__init__(weight, gain, lm_damping)
        m = np.asarray(mask, dtype=bool).reshape(-1)
        if m.shape != (3,) or not m.any():
            raise InputError(f"ComTask: mask must be three flags with at least one set; got {mask!r}")
        self._rows = np.flatnonzero(m)
        r = self._rows
        self._sel = slice(int(r[0]), int(r[-1]) + 1) if np.all(np.diff(r) == 1) else r  # a view when contiguous
        self._target: np.ndarray | None = None
        if target is not None:
            self.set_target(target)

    @property
    def target(self) -> np.ndarray | None:
        """Target (3,) in metres (None until set or captured; read-only: set a new one)."""
        return self._target

    @target.setter
    def target(self, value: np.ndarray | None) -> None:
        if value is not None:
            value = np.array(value, dtype=float)
            value.flags.writeable = False
        self._target = value

    @property
    def dim(self) -> int:
        return int(self._rows.size)

    def set_target(self, target: Any) -> None:
        """New (3,) target position in metres (non-finite raises ``InputError``)."""
        p = as_position(target, self.name)  # a copy
        p.flags.writeable = False
        self._target = p

    def prepare(self, state: RobotState) -> None:
        if self._target is None:
            self.target = state.com()

    def compute_error(self, state: RobotState) -> np.ndarray:
        self.prepare(state)
        return (state.com() - self.target)[self._rows]

    def compute_jacobian(self, state: RobotState) -> np.ndarray:
        return state.com_jacobian()[self._rows]

    def write_rows(self, state: RobotState, A: np.ndarray, b: np.ndarray) -> None:
        if not self._unit_weight:
            super().write_rows(state, A, b)
            return
        sel = self._sel
        A[...] = state.com_jacobian()[sel]
        np.subtract(self.target[sel], state.com()[sel], out=b)
        if self.gain != 1.0:
            b *= self.gain

    def compute_drift(self, state: RobotState) -> np.ndarray:
        return state.com_drift()[self._rows]
