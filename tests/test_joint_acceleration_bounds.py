"""Joint limits in acceleration form: a constant acceleration at a bound reaches the limit
exactly at the end of the horizon; conflicts (a joint already too fast) resolved in favour
of the position limit."""

from __future__ import annotations

import numpy as np
import pytest

import occtrl as oc
from occtrl.ik import JointPositionLimit, JointVelocityLimit
from occtrl.inverse_dynamics import DynamicsState, joint_acceleration_bounds


@pytest.fixture(scope="module")
def robot():
    return oc.robots.load("talos")


def test_bounds_keep_the_limits_over_the_horizon(robot):
    pl, vl = JointPositionLimit(robot), JointVelocityLimit(robot)
    rng = np.random.default_rng(0)
    T = 0.1
    st = DynamicsState(robot)
    q = np.array(robot.q0)
    v = np.zeros(robot.nv)
    v[6:] = rng.uniform(-0.5, 0.5, robot.nv - 6)
    st.update(q, v)
    lo, hi = joint_acceleration_bounds(st, pl, vl, T)
    assert np.all(np.isinf(lo[:6])) and np.all(np.isinf(hi[:6]))
    iv, iq = pl.idx_v, pl.idx_q
    vmax = robot.velocity_limit
    for a in (lo, hi):
        q_end = q[iq] + v[iv] * T + 0.5 * a[iv] * T * T
        v_end = v[iv] + a[iv] * T
        assert np.all(q_end >= pl.q_lower - 1e-12) and np.all(q_end <= pl.q_upper + 1e-12)
        assert np.all(np.abs(v_end) <= vmax[iv] + 1e-12)
    # each bound is tight: it meets the position or the velocity limit exactly
    for a, qlim, vsign in ((hi, pl.q_upper, 1.0), (lo, pl.q_lower, -1.0)):
        q_end = q[iq] + v[iv] * T + 0.5 * a[iv] * T * T
        v_end = v[iv] + a[iv] * T
        tight = np.isclose(q_end, np.clip(qlim, None if vsign < 0 else q[iq], None if vsign > 0 else q[iq]), atol=1e-12) | np.isclose(v_end, vsign * vmax[iv])
        assert tight.all()


def test_too_fast_near_a_limit_brakes(robot):
    pl, vl = JointPositionLimit(robot), JointVelocityLimit(robot)
    st = DynamicsState(robot)
    q = np.array(robot.q0)
    j = 3  # a leg joint
    iq, iv = pl.idx_q[j], pl.idx_v[j]
    q[iq] = pl.q_upper[j] - 1e-3
    v = np.zeros(robot.nv)
    v[iv] = 1.2 * robot.velocity_limit[iv]  # beyond the velocity limit, towards the position limit 1 mm away
    st.update(q, v)
    lo, hi = joint_acceleration_bounds(st, pl, vl, 0.1)
    # back under the velocity limit over T is not enough to stop within 1 mm: the position wins
    assert (-robot.velocity_limit[iv] - v[iv]) / 0.1 > 2 * (1e-3 - v[iv] * 0.1) / 0.01
    assert lo[iv] == hi[iv] == pytest.approx(2 * (1e-3 - v[iv] * 0.1) / 0.01)
    assert np.all(lo <= hi)
