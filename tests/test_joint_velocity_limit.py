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
