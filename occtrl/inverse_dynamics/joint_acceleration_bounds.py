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
    pl = position_limit
    iv = pl.sel_v  # a view when the bounded joints are contiguous
    q = state.q[pl.sel_q]
    # the displacement bounds of JointPositionLimit.compute_bounds, on the bounded joints only
    dq_lo, dq_hi = np.minimum(pl.gain * (pl.q_lower - q), 0.0), np.maximum(pl.gain * (pl.q_upper - q), 0.0)
    vb = v[iv]
    k = 2.0 / (T * T)
    lo_p, hi_p = k * (dq_lo - vb * T), k * (dq_hi - vb * T)
    vmax = velocity_limit.velocity_limit
    with np.errstate(invalid="ignore"):  # (inf - v is inf: v is finite)
        lo, hi = (-vmax - v) / T, (vmax - v) / T
    lo[iv] = np.minimum(np.maximum(lo[iv], lo_p), hi_p)
    hi[iv] = np.maximum(np.minimum(hi[iv], hi_p), lo_p)
    return lo, hi
