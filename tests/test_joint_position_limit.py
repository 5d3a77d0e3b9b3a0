"""Joint-position limits: bounds on dq keep q + dq inside the URDF limits."""

import numpy as np
import pinocchio as pin

import occtrl as oc
from occtrl.ik import JointPositionLimit, RobotState


def test_bounds_keep_configuration_inside():
    robot = oc.robots.load("talos")
    lim = JointPositionLimit(robot)
    st = RobotState(robot)
    st.update(robot.q0)
    lo, hi = lim.compute_bounds(st, 0.01)
    assert np.all(np.isinf(lo[:6])) and np.all(lo <= 0) and np.all(hi >= 0)
    for dq in (lo, hi):
        q = pin.integrate(robot.model, robot.q0, np.where(np.isfinite(dq), dq, 0.0))
        assert robot.within_limits(q, tol=1e-12)
        np.testing.assert_allclose(q[lim.idx_q], np.where(dq is lo, robot.lower, robot.upper)[lim.idx_q], atol=1e-12)
