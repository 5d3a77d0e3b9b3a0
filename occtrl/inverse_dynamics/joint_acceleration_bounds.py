"""Joint position and velocity limits as bounds on the joint accelerations."""

from __future__ import annotations

import numpy as np

from ..ik.limits import JointPositionLimit, JointVelocityLimit
from ..ik.robot_state import RobotState


def joint_acceleration_bounds(
    state: RobotState, position_limit: JointPositionLimit, velocity_limit: JointVelocityLimit, horizon: float
) -> tuple[np.ndarray, np.ndarray]:
    """Bounds ``lo <= v̇ <= hi`` (nv,) that keep the joints within their limits over ``horizon``.

    Constant acceleration over the horizon T: the position ``q + v T + v̇ T²/2`` stays within
    the position limits (the displacement bounds of :class:`~occtrl.ik.JointPositionLimit`)
    and the velocity ``v + v̇ T`` within the velocity limits. Where both cannot hold (a joint
    too fast too close to its limit) the position bound wins: ``lo = hi`` = the braking
    acceleration it asks for. Unbounded coordinates (the free-flyer) get ``±inf``.

    Args:
        state: the current state (q, v).
        position_limit, velocity_limit: the limits of :mod:`occtrl.ik.limits`.
        horizon: T in seconds (> 0); longer is more cautious.

    Returns:
        lo, hi (nv,) in rad/s² (m/s²).
    """
    T = horizon
    v = state.v
    dq_lo, dq_hi = position_limit.compute_bounds(state, 1.0)
    dv = velocity_limit.compute_bounds(state, 1.0)[1]
    with np.errstate(invalid="ignore"):  # inf - inf never happens: v is finite
        lo_p = 2.0 * (dq_lo - v * T) / (T * T)
        hi_p = 2.0 * (dq_hi - v * T) / (T * T)
        lo_v = (-dv - v) / T
        hi_v = (dv - v) / T
    lo = np.minimum(np.maximum(lo_p, lo_v), hi_p)
    hi = np.maximum(np.minimum(hi_p, hi_v), lo_p)
    return lo, hi
