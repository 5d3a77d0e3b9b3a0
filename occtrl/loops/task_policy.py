"""The interface between a controller and the whole-body layer: ``reference = policy(t, x)``."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from .task_reference import TaskReference


class TaskPolicy(Protocol):
    """A task-space controller as the loops call it.

    ``reference = policy(t, x)``: ``t`` the loop time in seconds, ``x = [p, ṗ]`` (2d,) the
    measured task state (stacked positions of the driven frames, metres, and their
    velocities, m/s). It returns a :class:`TaskReference` valid over ``[t0, t1)``; the loop
    reads it at its own rate and asks again at ``t1``. :class:`LearnedImpedance`,
    :class:`TrajectoryPolicy`, :class:`MPCPolicy` and :class:`PolicySequence` are policies.
    """

    def __call__(self, t: float, x: np.ndarray | None) -> TaskReference: ...
