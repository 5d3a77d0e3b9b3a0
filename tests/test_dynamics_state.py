"""DynamicsState (one computeAllTerms pass) against Pinocchio's separate algorithms."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from ik_support import random_configuration

import occtrl as oc
from occtrl.inverse_dynamics import DynamicsState


@pytest.mark.parametrize("name", ["talos", "g1"])
def test_matches_separate_algorithms(name):
    robot = oc.robots.load(name)
    model = robot.model
    rng = np.random.default_rng(1)
    st = DynamicsState(robot)
    for _ in range(3):
        q = random_configuration(robot, rng)
        v = rng.standard_normal(robot.nv)
        st.update(q, v)
        data = model.createData()
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(st.M, M, atol=1e-12)
        np.testing.assert_allclose(st.h, pin.rnea(model, data, q, v, np.zeros(robot.nv)), atol=1e-10)
        pin.forwardKinematics(model, data, q, v, np.zeros(robot.nv))
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for frame in ("left_foot", "right_hand"):
            fid = robot.frame_id(frame)
            np.testing.assert_allclose(st.local_jacobian(fid), pin.getFrameJacobian(model, data, fid, pin.LOCAL), atol=1e-12)
            np.testing.assert_allclose(st.frame_bias_acceleration(fid), pin.getFrameAcceleration(model, data, fid, pin.LOCAL).vector, atol=1e-10)
            np.testing.assert_allclose(st.placement(fid).homogeneous, data.oMf[fid].homogeneous, atol=1e-12)
        ref = model.createData()
        pin.centerOfMass(model, ref, q, v, np.zeros(robot.nv))
        np.testing.assert_allclose(st.com(), ref.com[0], atol=1e-12)
        np.testing.assert_allclose(st.com_drift(), ref.acom[0], atol=1e-10)
        np.testing.assert_allclose(st.com_jacobian(), pin.jacobianCenterOfMass(model, model.createData(), q), atol=1e-12)
