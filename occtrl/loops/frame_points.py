"""The task space of the loops: stacked world positions of robot frames, and their velocities."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ..exceptions import InputError
from ..robots.robot import Robot


class FramePoints:
    """Positions (3k,) and linear velocities (3k,) of ``k`` frames, world frame.

    One forward-kinematics pass per measurement on a data buffer of its own (the robot's
    and the controllers' buffers are left alone).

    Args:
        robot: the robot.
        frames: frame names (common or URDF), e.g. ``["left_hand", "right_hand"]``.
    """

    def __init__(self, robot: Robot, frames: Sequence[str]) -> None:
        if not frames:
            raise InputError("FramePoints: no frames")
        self.robot, self.frames = robot, tuple(frames)
        self.ids = [robot.frame_id(f) for f in self.frames]
        self._data = robot.model.createData()

    @property
    def dim(self) -> int:
        """Task dimension, 3 per frame."""
        return 3 * len(self.ids)

    def measure(self, q: np.ndarray, v: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(p, ṗ)`` (3k,) each at ``(q, v)`` (velocity zero when ``v`` is None)."""
        m, d = self.robot.model, self._data
        if v is None:
            pin.forwardKinematics(m, d, q)
        else:
            pin.forwardKinematics(m, d, q, v)
        p, pd = np.empty(self.dim), np.zeros(self.dim)
        for i, fid in enumerate(self.ids):
            p[3 * i : 3 * i + 3] = pin.updateFramePlacement(m, d, fid).translation
            if v is not None:
                pd[3 * i : 3 * i + 3] = pin.getFrameVelocity(m, d, fid, pin.LOCAL_WORLD_ALIGNED).linear
        return p, pd

    def along(self, q: np.ndarray, v: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(P, Ṗ)`` (N, 3k) over configurations (N, nq) and velocities (N, nv) or None."""
        q = np.asarray(q, float)
        P, Pd = np.empty((len(q), self.dim)), np.zeros((len(q), self.dim))
        for k in range(len(q)):
            P[k], Pd[k] = self.measure(q[k], None if v is None else v[k])
        return P, Pd
