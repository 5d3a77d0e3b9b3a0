"""The result of :meth:`occtrl.models.DMP.rollout` with ``full=True``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DMPRollout:
    """A rollout: time (T,) in s, positions (T, D), velocities (T, D) per s, phase (T,)."""

    t: np.ndarray
    x: np.ndarray
    dx: np.ndarray
    s: np.ndarray
