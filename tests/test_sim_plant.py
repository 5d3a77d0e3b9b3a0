"""The plant against closed forms: standing still (weight on the soles, moments balanced
about the CoM), Newton-Euler of the whole robot at every step, momentum change of the free
robot under a push, torque limits, contact forces that push, falls that end a run cleanly."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from occtrl.exceptions import InputError
from occtrl.sim import FallDetector, MujocoPlant, Push, StandingPD, run


@pytest.fixture(scope="module")
def talos():
    return MujocoPlant("talos")


def centroidal_rate(plant, qpos, qvel, q, v):
    """d/dt of the centroidal momentum (Pinocchio) with the acceleration MuJoCo's forces
    give at this step, ``M⁻¹ (qfrc_smooth + qfrc_constraint)`` (not the solver's iterate)."""
    m, d = plant.model, plant.data
    qacc = np.zeros((1, m.nv))
    mujoco.mj_solveM(m, d, qacc, (d.qfrc_smooth + d.qfrc_constraint).reshape(1, -1))
    a = plant.map.a_from_mujoco(qpos, qvel, qacc[0])
    model, data = plant.robot.model, plant.robot.data
    pin.computeCentroidalMomentumTimeVariation(model, data, q, v, a)
    pin.framesForwardKinematics(model, data, q)
    return np.array(data.dhg.vector), data.com[0].copy()


def test_stands_still_2s_closed_forms(talos):
    """Standing still under PD + static torques: Σ f_z = m g, Σ f = -m g, the moments of
    the sole wrenches about the CoM cancel; torques within limits, normal forces >= 0."""
    plant = talos
    plant.reset()
    com0 = plant.com()
    tr = run(plant, StandingPD(plant.robot), duration=2.0)
    assert not tr.fell and tr.t.shape == (2000,)
    assert np.all(np.abs(tr.tau) <= plant.effort_limit + 1e-12)
    assert np.all(tr.contact_forces[:, :, 2] >= 0.0)
    np.testing.assert_allclose(plant.com(), com0, atol=0.01)
    weight = plant.mass * 9.81
    last = tr.contact_forces[-500:]  # the last 0.5 s, at rest
    F = last[:, :, :3].sum(axis=1).mean(axis=0)
    np.testing.assert_allclose(F, [0.0, 0.0, weight], atol=2e-3 * weight)
    model, data = plant.robot.model, plant.robot.data
    moments = []
    for k in range(len(tr.t) - 500, len(tr.t), 50):
        q = tr.q[k]
        c = pin.centerOfMass(model, data, q)
        pin.framesForwardKinematics(model, data, q)
        o = [data.oMf[plant.robot.frame_id(s)].translation for s in plant.soles]
        moments.append(sum(w[3:] + np.cross(o_s - c, w[:3]) for w, o_s in zip(tr.contact_forces[k], o)))
    assert np.abs(np.mean(moments, axis=0)).max() < 2e-3 * weight * 0.1  # < 0.2 % of m g x 10 cm


def test_newton_euler_every_step_with_a_push(talos):
    """ḣ = Σ sole wrenches + push + m g (about the CoM) at every step, to round-off."""
    plant = talos
    plant.reset()
    ctrl = StandingPD(plant.robot)
    push = Push("torso", [25.0, -8.0, 0.0], 0.05, 0.05, angular_impulse=[0.0, 0.0, 1.0])
    plant.push(push)
    mg = plant.mass * np.asarray(plant.robot.model.gravity.linear)
    worst = 0.0
    for _ in range(200):
        qpos, qvel, q, v = plant.data.qpos.copy(), plant.data.qvel.copy(), plant.q, plant.v
        pushed = push.active(plant.step_index, plant.dt)
        plant.step(ctrl(plant.t, plant.x))
        dh, c = centroidal_rate(plant, qpos, qvel, q, v)
        W = plant.sole_wrenches()
        data = plant.robot.data
        F = W[:, :3].sum(axis=0) + mg
        T = sum(W[i, 3:] + np.cross(data.oMf[plant.robot.frame_id(s)].translation - c, W[i, :3]) for i, s in enumerate(plant.soles))
        if pushed:
            w = push.wrench(plant.dt)
            F, T = F + w[:3], T + w[3:] + np.cross(data.oMf[plant.robot.frame_id("torso")].translation - c, w[:3])
        worst = max(worst, np.abs(dh - np.concatenate([F, T])).max())
    assert worst < 1e-8 * plant.mass * 9.81


def test_push_momentum_in_the_air():
    """Free robot in the air: Δ(linear momentum) = impulse + m g T whatever the base
    orientation; a pure torque changes the angular momentum about the CoM by its angular
    impulse (RK4 keeps the integration error below 1e-6 N·s)."""
    plant = MujocoPlant("talos", integrator="rk4")
    model, data = plant.robot.model, plant.robot.data
    q = plant.q0.copy()
    q[2] += 2.0
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.3, -0.5, 1.0)).coeffs()
    n = 50
    for push in (Push("torso", [30.0, -10.0, 5.0], 0.02, 0.01), Push("torso", np.zeros(3), 0.015, 0.0, angular_impulse=[2.0, -1.0, 3.0])):
        plant.reset(q)
        plant.push(push)
        h0 = pin.computeCentroidalMomentum(model, data, plant.q, plant.v).vector.copy()
        for _ in range(n):
            plant.step(np.zeros(plant.robot.nv - 6))
        dh = pin.computeCentroidalMomentum(model, data, plant.q, plant.v).vector - h0
        np.testing.assert_allclose(dh[:3], push.impulse + plant.mass * model.gravity.linear * n * plant.dt, atol=1e-6)
        if not push.impulse.any():
            np.testing.assert_allclose(dh[3:], push.angular_impulse, atol=1e-6)
        assert not plant.fallen


def test_torques_clamped_to_effort_limits(talos):
    plant = talos
    plant.reset()
    tau = 10.0 * plant.effort_limit * np.where(np.arange(plant.effort_limit.size) % 2, 1.0, -1.0)
    plant.step(tau)
    np.testing.assert_array_equal(plant.tau, np.clip(tau, -plant.effort_limit, plant.effort_limit))
    applied = plant.map.force_from_mujoco(plant.data.qpos, plant.data.qfrc_actuator)[6:]
    np.testing.assert_allclose(applied, plant.tau, rtol=1e-12)  # what MuJoCo applied, in Pinocchio's joint order
    assert tau[0] == -10.0 * plant.effort_limit[0]  # the caller's array is untouched


def test_fall_ends_run_cleanly(talos):
    """No torque: the robot collapses; the run stops at the fall with finite states."""
    plant = talos
    plant.reset()
    tr = run(plant, lambda t, x: np.zeros(plant.robot.nv - 6), duration=3.0)
    assert tr.fell and 0.1 < tr.fall_time < 3.0
    assert tr.fall_reason
    assert tr.t[-1] == pytest.approx(tr.fall_time - plant.dt)
    for a in (tr.q, tr.v, tr.tau, tr.contact_forces):
        assert np.isfinite(a).all()


def test_diverging_simulation_is_a_fall_not_nan(talos):
    plant = talos
    plant.reset()
    plant.push(Push("torso", [1e12, 0.0, 0.0], 0.001, 0.0))
    tr = run(plant, StandingPD(plant.robot), duration=0.1)
    assert tr.fell
    assert np.isfinite(plant.q).all() and np.isfinite(plant.v).all()
    assert np.isfinite(tr.q).all()


def test_fall_by_contact_other_than_soles():
    plant = MujocoPlant("talos", fall=FallDetector(height_ratio=0.05))
    q = plant.q0.copy()
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.0, np.pi / 2, 0.0)).coeffs()  # lying on its front
    q[2] = 0.3
    plant.reset(q)
    for _ in range(500):
        plant.step(np.zeros(plant.robot.nv - 6))
        if plant.fallen:
            break
    assert plant.fallen and "touches the ground" in plant.fall_reason


@pytest.mark.parametrize("name", ["g1", "romeo"])
def test_other_humanoids_stand(name):
    plant = MujocoPlant(name)
    tr = run(plant, StandingPD(plant.robot), duration=2.0, record_every=10)
    assert not tr.fell
    assert np.all(tr.contact_forces[:, :, 2] >= 0.0)
    assert tr.contact_forces[-1, :, 2].sum() == pytest.approx(plant.mass * 9.81, rel=0.01)


def test_bad_torques(talos):
    plant = talos
    plant.reset()
    with pytest.raises(InputError, match="shape"):
        plant.step(np.zeros(3))
    tau = np.zeros(plant.robot.nv - 6)
    tau[4] = np.nan
    with pytest.raises(InputError, match=plant.robot.model.names[6]):
        plant.step(tau)
    with pytest.raises(InputError, match="integrator"):
        MujocoPlant("talos", integrator="verlet")
