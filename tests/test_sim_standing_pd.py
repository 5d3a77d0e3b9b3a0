"""Static torques solve the floating-base equilibrium; the PD law."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import occtrl as oc
from occtrl.exceptions import InputError
from occtrl.sim import StandingPD, static_torques


@pytest.mark.parametrize("name", ["talos", "g1"])
def test_static_equilibrium(name):
    robot = oc.robots.load(name)
    tau, f = static_torques(robot, robot.q0)
    model, data = robot.model, robot.model.createData()
    g = pin.computeGeneralizedGravity(model, data, robot.q0)
    pin.computeJointJacobians(model, data, robot.q0)
    pin.updateFramePlacements(model, data)
    J = np.vstack([pin.getFrameJacobian(model, data, robot.frame_id(s), pin.LOCAL_WORLD_ALIGNED) for s in ("left_foot", "right_foot")])
    residual = np.concatenate([np.zeros(6), tau]) + J.T @ f.ravel() - g  # Sᵀτ + J_cᵀ f = g
    assert np.abs(residual).max() < 1e-9 * np.abs(g).max()
    assert f[:, 2].sum() == pytest.approx(pin.computeTotalMass(model) * 9.81, rel=1e-9)


def test_pd_law_and_checks():
    robot = oc.robots.load("talos")
    pd = StandingPD(robot)
    x = np.concatenate([robot.q0, np.zeros(robot.nv)])
    np.testing.assert_allclose(pd(0.0, x), pd.tau_static)
    x[7] += 0.01
    x[robot.nq + 6 + 1] = 0.5
    tau = pd(0.0, x)
    assert tau[0] == pytest.approx(pd.tau_static[0] - 0.01 * pd.kp[0])
    assert tau[1] == pytest.approx(pd.tau_static[1] - 0.5 * pd.kd[1])
    assert np.all(pd.kp <= robot.model.effortLimit[6:] / 0.1 + 1e-9)
    with pytest.raises(InputError):
        StandingPD(robot, angle=0.0)
