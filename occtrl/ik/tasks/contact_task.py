"""A contact: a frame (a foot) held fixed where it is."""

from __future__ import annotations

import numpy as np

from ...robots.robot import Robot
from .frame_task import FrameTask


class ContactTask(FrameTask):
    """Hold a frame's full pose fixed (a foot flat on the ground).

    The pose is captured at the first step (or given as ``target``) and kept until
    :meth:`reset`; ``set_target`` moves the contact (e.g. after a step).

    Args:
        robot, frame, weight: as :class:`FrameTask`.
        target: optional contact pose (``pinocchio.SE3`` or (4, 4)).
    """

    def __init__(self, robot: Robot, frame: str, weight: float | np.ndarray = 1.0, target=None) -> None:
        super().__init__(robot, frame, "pose", weight, gain=1.0)
        if target is not None:
            self.set_target(target)

    def reset(self) -> None:
        """Forget the contact pose: the next step captures the current one."""
        self.p_target = None
        self.R_target = None
