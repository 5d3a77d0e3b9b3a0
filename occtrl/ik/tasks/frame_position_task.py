"""Position of a frame (3-D)."""

from __future__ import annotations

import numpy as np

from ...robots.robot import Robot
from .frame_task import FrameTask


class FramePositionTask(FrameTask):
    """``FrameTask`` on the position only: e = p - p* (m, world axes).

    Args:
        robot, frame, weight, gain: as :class:`FrameTask`.
        target: optional (3,) position (m).
    """

    def __init__(self, robot: Robot, frame: str, weight: float | np.ndarray = 1.0, gain: float = 1.0,
                 target: np.ndarray | None = None) -> None:
        super().__init__(robot, frame, "position", weight, gain)
        if target is not None:
            self.set_target(target)
