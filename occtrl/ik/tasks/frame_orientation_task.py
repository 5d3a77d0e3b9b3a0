"""Orientation of a frame (3-D)."""

from __future__ import annotations

import numpy as np

from ...robots.robot import Robot
from .frame_task import FrameTask


class FrameOrientationTask(FrameTask):
    """``FrameTask`` on the orientation only: e = log3(R*^T R) (rad, frame axes).

    Args:
        robot, frame, weight, gain: as :class:`FrameTask`.
        target: optional (3, 3) rotation.
    """

    def __init__(self, robot: Robot, frame: str, weight: float | np.ndarray = 1.0, gain: float = 1.0,
                 target: np.ndarray | None = None) -> None:
        super().__init__(robot, frame, "orientation", weight, gain)
        if target is not None:
            self.set_target(target)
