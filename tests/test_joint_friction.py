"""JointFriction: the URDF's damping and friction, the look-ahead, the band."""

from __future__ import annotations

import numpy as np
import pytest

import occtrl as oc
from occtrl.exceptions import InputError
from occtrl.loops import JointFriction


def test_compensation_formula_on_talos():
    robot = oc.robots.load("talos")
    jf = JointFriction(robot, lookahead=0.05, band=0.05)
    assert jf.active
    m = robot.model
    rng = np.random.default_rng(0)
    v, dv = rng.normal(scale=0.05, size=(2, robot.nv))
    want = np.array(m.damping[6:]) * v[6:] + np.array(m.friction[6:]) * np.clip((v[6:] + 0.05 * dv[6:]) / 0.05, -1, 1)
    np.testing.assert_allclose(jf.torque(v, dv), want)
    assert not jf.torque(np.zeros(robot.nv), np.zeros(robot.nv)).any()  # at rest, nothing asked: friction holds
    fast = jf.torque(np.full(robot.nv, 1.0), np.zeros(robot.nv))
    np.testing.assert_allclose(fast, np.array(m.damping[6:]) + np.array(m.friction[6:]))  # saturated
    with pytest.raises(InputError, match="lookahead"):
        JointFriction(robot, lookahead=-1.0)


def test_tanh_saturation_and_coulomb_limit():
    robot = oc.robots.load("talos")
    m = robot.model
    limit = 0.5 * np.array(m.effortLimit[6:])
    jf = JointFriction(robot, lookahead=0.0, band=0.1, saturation="tanh", coulomb_limit=limit)
    v = np.random.default_rng(1).normal(scale=0.2, size=robot.nv)
    want = np.array(m.damping[6:]) * v[6:] + np.minimum(m.friction[6:], limit) * np.tanh(v[6:] / 0.1)
    np.testing.assert_allclose(jf.torque(v), want)
    np.testing.assert_allclose(jf.torque(v, np.ones(robot.nv)), want)  # no look-ahead: the accelerations do not count
    assert (np.minimum(m.friction[6:], limit) < np.array(m.friction[6:])).any()  # the cap binds somewhere (grippers)
    with pytest.raises(InputError, match="saturation"):
        JointFriction(robot, saturation="sign")
    with pytest.raises(InputError, match="coulomb_limit"):
        JointFriction(robot, coulomb_limit=np.ones(3))


def test_one_model_for_the_inverse_dynamics_and_the_physical_loop():
    """The inverse dynamics' friction term in h is a JointFriction (the physical loop's
    class): the equations of motion of its answer hold with that model's torques
    (crba / rnea oracle), and they fail without them."""
    import pinocchio as pin

    from occtrl.ik import ComTask, PostureTask
    from occtrl.inverse_dynamics import AccelerationTask, InverseDynamics, SoleContact
    from occtrl.robots import JointFriction as RobotsJointFriction

    assert JointFriction is RobotsJointFriction
    robot = oc.robots.load("talos")
    soles = [SoleContact(f, np.zeros(3), np.array([0.1, 0.05])) for f in ("left_foot", "right_foot")]
    q0 = robot.q0
    levels = [[AccelerationTask(ComTask(robot), 50.0)], [AccelerationTask(PostureTask(robot, q0), 50.0)]]
    wbc = InverseDynamics(robot, soles, levels)
    assert isinstance(wbc.friction, JointFriction) and wbc.friction.saturation == "tanh" and wbc.friction.lookahead == 0.0
    v = np.zeros(robot.nv)
    v[6:] = np.random.default_rng(2).normal(scale=0.3, size=robot.nv - 6)
    tau, info = wbc.step(q0, v)
    assert info.status == "solved"
    model, data = robot.model, robot.model.createData()
    rhs = np.zeros(robot.nv)
    rhs[6:] = tau
    pin.computeJointJacobians(model, data, q0)
    pin.updateFramePlacements(model, data)
    for i, c in enumerate(soles):
        J = pin.getFrameJacobian(model, data, robot.frame_id(c.frame), pin.LOCAL)
        rhs += J.T @ info.local_wrenches[i]
    lhs = pin.rnea(model, data, q0, v, np.asarray(info.dv))
    friction = np.r_[np.zeros(6), wbc.friction.torque(v)]
    assert np.abs(friction).max() > 1.0  # the friction matters here
    np.testing.assert_allclose(lhs + friction, rhs, atol=1e-6)
