"""Joint-position limits as bounds on the displacement of one step."""

from __future__ import annotations

import numpy as np

from ...robots.robot import Robot
from ..robot_state import RobotState
from .limit import Limit


class JointPositionLimit(Limit):
    """``lower - q <= dq <= upper - q`` on every bounded 1-DoF joint (the free-flyer is free).

    Args:
        robot: the robot (limits from its URDF: ``robot.lower / robot.upper``).
        gain: fraction of the distance to a limit allowed in one step, in (0, 1]
            (1 = may reach the limit in one step).
    """

    def __init__(self, robot: Robot, gain: float = 1.0) -> None:
        model = robot.model
        iq, iv = [], []
        for j in model.joints[1:]:
            if j.nq == 1 and j.nv == 1:
                iq.append(j.idx_q)
                iv.append(j.idx_v)
        iq_a, iv_a = np.array(iq, dtype=int), np.array(iv, dtype=int)
        lo, hi = robot.lower[iq_a], robot.upper[iq_a]
        keep = np.isfinite(lo) | np.isfinite(hi)
        self.idx_q, self.idx_v = iq_a[keep], iv_a[keep]
        self.q_lower, self.q_upper = lo[keep], hi[keep]
        self.gain = float(gain)
        self.nv = model.nv
        # views instead of index arrays when the bounded joints are contiguous (most robots)
        contiguous = self.idx_q.size and np.all(np.diff(self.idx_q) == 1) and np.all(np.diff(self.idx_v) == 1)
        self.sel_q = slice(int(self.idx_q[0]), int(self.idx_q[-1]) + 1) if contiguous else self.idx_q
        self.sel_v = slice(int(self.idx_v[0]), int(self.idx_v[-1]) + 1) if contiguous else self.idx_v

    def compute_bounds(self, state: RobotState, dt: float) -> tuple[np.ndarray, np.ndarray]:
        lo = np.full(self.nv, -np.inf)
        hi = np.full(self.nv, np.inf)
        q = state.q[self.idx_q]
        # min/max with 0: a start configuration a hair outside its limits still leaves dq = 0 feasible
        lo[self.idx_v] = np.minimum(self.gain * (self.q_lower - q), 0.0)
        hi[self.idx_v] = np.maximum(self.gain * (self.q_upper - q), 0.0)
        return lo, hi

    def write_bounds(self, state: RobotState, dt: float, lower: np.ndarray, upper: np.ndarray) -> None:
        q = state.q[self.sel_q]
        iv = self.sel_v
        lo, hi = self.q_lower - q, self.q_upper - q
        if self.gain != 1.0:
            lo *= self.gain
            hi *= self.gain
        lower[iv] = np.maximum(lower[iv], np.minimum(lo, 0.0, out=lo), out=lo)
        upper[iv] = np.minimum(upper[iv], np.maximum(hi, 0.0, out=hi), out=hi)
