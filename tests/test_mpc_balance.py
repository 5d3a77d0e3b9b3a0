"""MPCBalance: the measured model state against an independent computation (CoM by
finite differences, momentum as the bodies' sum, torso angle), the plan's CoP in the
polygon through a push, the tasks' references the plan's at every step, bad input named."""

import numpy as np
import pinocchio as pin
import pytest

from occtrl.exceptions import InputError
from occtrl.inverse_dynamics import CentroidalMomentumTask
from occtrl.loops import MPCBalance, sole_polygon
from occtrl.sim import MujocoPlant, Push, run


@pytest.fixture(scope="module")
def plant():
    return MujocoPlant("talos")


def test_measured_state(plant):
    robot = plant.robot
    rng = np.random.default_rng(0)
    q = pin.integrate(robot.model, plant.q0, 0.05 * rng.standard_normal(robot.model.nv))
    v = 0.3 * rng.standard_normal(robot.model.nv)
    x = np.r_[q, v]
    lipm = MPCBalance(plant, 100.0)
    s = lipm.measure(x)
    h = 1e-6
    dc = (robot.com(pin.integrate(robot.model, q, h * v)) - robot.com(pin.integrate(robot.model, q, -h * v))) / (2 * h)
    np.testing.assert_allclose(s, np.r_[robot.com(q)[:2], dc[:2]], atol=1e-7)
    fly = MPCBalance(plant, 100.0, momentum_damping=5.0, flywheel=True, torso_inertia=6.0)
    s8 = fly.measure(x)
    np.testing.assert_allclose(s8[:4], s, atol=1e-12)
    L = CentroidalMomentumTask(robot).momentum(q, v)
    mg = plant.mass * 9.81
    np.testing.assert_allclose(s8[4:6], [L[1] / mg, -L[0] / mg], atol=1e-12)
    R = robot.frame_placement(q, "torso_2_link").rotation @ robot.frame_placement(plant.q0, "torso_2_link").rotation.T
    th = pin.log3(R)
    np.testing.assert_allclose(s8[6:8], 6.0 * np.array([th[1], -th[0]]) / mg, atol=1e-12)


@pytest.mark.parametrize("flywheel", [False, True])
def test_plan_in_the_polygon_and_references_tracked(plant, flywheel):
    kw = dict(momentum_damping=5.0, flywheel=True, torso_inertia=6.0, dt=0.04) if flywheel else {}
    ctrl = MPCBalance(plant, 200.0, **kw)
    plant.reset()
    seen = []

    def spy(t, x):
        tau = ctrl(t, x)
        c, cd, cdd = ctrl.plan.reference(t)
        seen.append(np.allclose(ctrl.com.velocity, np.r_[cd, 0.0]) and np.allclose(ctrl.com.acceleration, np.r_[cdd, 0.0])
                    and np.allclose(ctrl.com.task.target, np.r_[c, ctrl.z0]))  # fmt: skip
        if flywheel:
            L, dL = ctrl.plan.momentum_reference(t)
            seen[-1] &= np.allclose(ctrl.momentum.velocity, np.r_[L, 0.0]) and np.allclose(ctrl.momentum.acceleration, np.r_[dL, 0.0])
        return tau

    tr = run(plant, spy, 0.4, [Push("torso", [15.0, 0.0, 0.0], 0.1, 0.1)], record_every=10)
    assert not tr.fell and all(seen)
    inner = sole_polygon(plant).shrunk(ctrl.mpc.margin)
    assert len(ctrl.log) == 40  # 100 Hz
    assert all(inner.distance(r[3]) <= 1e-8 for r in ctrl.log)
    assert max(r[7][0] for r in ctrl.log) > 0.05  # the push moved the planned CMP (= the CoP without a flywheel) forward
    rep = ctrl.report()
    assert rep["torque_ratio_max"] <= 1.0 + 1e-6 and rep["wbc_min_normal_force_N"] >= -1e-6
    assert (tr.contact_forces[..., 2] >= 0).all()


def test_bad_input_is_named(plant):
    with pytest.raises(InputError, match="momentum"):
        MPCBalance(plant, 100.0, flywheel=True)
    with pytest.raises(InputError, match="replan"):
        MPCBalance(plant, 100.0, replan=0.0)


def torso_tilt(plant, q):
    R0 = plant.robot.frame_placement(plant.q0, "torso_2_link").rotation
    return float(np.linalg.norm(pin.log3(plant.robot.frame_placement(q, "torso_2_link").rotation @ R0.T)))


def test_push_recovered_upright_where_the_pd_stays_folded(plant):
    """30 N·s (the ankle strategy's limit: 30-31.25 N·s with the torso held upright) on the
    momentum WBC: both stand, by the hip; the MPC plans the flywheel back to rest and ends upright,
    the PD (momentum damped to zero, no angle to return to) stays folded at the hips.
    Measured: final tilt 0.14 rad (MPC) vs 1.36 rad (PD)."""
    from occtrl.loops import ComPDBalance
    from occtrl.sim import PushProtocol

    proto = PushProtocol()
    mpc = MPCBalance(plant, 200.0, momentum_damping=5.0, flywheel=True, flywheel_limits=(40.0, 300.0, 10.0), torso_inertia=6.0,
                     dt=0.04, offset_weight=1.0)  # fmt: skip
    tr_mpc = proto.trial(plant, mpc, 30.0, record_every=100)
    pd = ComPDBalance(plant, 200.0, momentum_damping=5.0)
    tr_pd = proto.trial(plant, pd, 30.0, record_every=100)
    assert not tr_mpc.fell and not tr_pd.fell
    poly = sole_polygon(plant)
    assert max(poly.distance(r[7]) for r in mpc.log) > 0.02  # the plan's CMP left the soles: the hip was planned
    assert torso_tilt(plant, tr_mpc.q[-1]) < 0.3
    assert torso_tilt(plant, tr_pd.q[-1]) > 1.0
    for c, tr in ((mpc, tr_mpc), (pd, tr_pd)):
        rep = c.report()
        assert rep["torque_ratio_max"] <= 1.0 + 1e-6 and rep["wbc_min_normal_force_N"] >= -1e-6
        assert (tr.contact_forces[..., 2] >= 0).all()
