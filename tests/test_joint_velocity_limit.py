"""Joint-velocity limits: |dq| <= v_max dt."""

import numpy as np
import pytest

import occtrl as oc
from occtrl.exceptions import InputError
from occtrl.ik import JointVelocityLimit, RobotState


def test_bounds_scale_with_dt():
    robot = oc.robots.load("talos")
    lim = JointVelocityLimit(robot)
    st = RobotState(robot)
    st.update(robot.q0)
    lo, hi = lim.compute_bounds(st, 0.02)
    np.testing.assert_allclose(hi, robot.velocity_limit * 0.02)
    np.testing.assert_allclose(lo, -hi)
    with pytest.raises(InputError):
        JointVelocityLimit(robot, velocity_limit=np.zeros(robot.nv))


def test_limits_and_scale_are_checked():
    # issue 15 (catalogue): a string limit a raw float() error, scale=None / NaN a raw
    # TypeError / NaN bounds; inf stays "unbounded"
    robot = oc.robots.planar_arm(3)
    assert np.isinf(JointVelocityLimit(robot, [1.0, np.inf, 2.0]).velocity_limit[1])
    for v in ("abc", [[1.0, 2.0], [3.0]]):
        with pytest.raises(InputError, match="velocity_limit"):
            JointVelocityLimit(robot, v)
    for scale in (None, "abc", np.nan, np.inf, 0.0, np.ones(3)):
        with pytest.raises(InputError, match="scale"):
            JointVelocityLimit(robot, scale=scale)
