"""The MuJoCo <-> Pinocchio map: frames, CoM, mass matrix, kinetic energy and bias forces
agree with Pinocchio (the oracle) to 1e-8 on random configurations of every humanoid."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import occtrl as oc
from occtrl.exceptions import InputError
from occtrl.sim import StateMap, build_plant_model

ROBOTS = ("talos", "g1", "icub", "romeo")
TOL = 1e-8


@pytest.fixture(scope="module", params=ROBOTS)
def plant_model(request):
    return build_plant_model(oc.robots.load(request.param))


def random_states(robot, n, seed=0):
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(robot.lower), robot.lower, -1.0)
    hi = np.where(np.isfinite(robot.upper), robot.upper, 1.0)
    for _ in range(n):
        pin.seed(int(rng.integers(1 << 30)))
        yield pin.randomConfiguration(robot.model, lo, hi), rng.normal(size=robot.nv)


def mujoco_at(pm, q, v):
    m = pm.model
    m.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    d = mujoco.MjData(m)
    d.qpos[:] = pm.state_map.q_to_mujoco(q)
    d.qvel[:] = pm.state_map.v_to_mujoco(d.qpos, v)
    mujoco.mj_forward(m, d)
    return d


def test_round_trip_and_quaternion_order(plant_model):
    sm, robot = plant_model.state_map, plant_model.robot
    for q, v in random_states(robot, 3):
        qpos = sm.q_to_mujoco(q)
        np.testing.assert_array_equal(qpos[3:7], q[[6, 3, 4, 5]])  # w x y z <- x y z w
        np.testing.assert_allclose(sm.q_from_mujoco(qpos), q, atol=0)
        np.testing.assert_allclose(sm.v_from_mujoco(qpos, sm.v_to_mujoco(qpos, v)), v, atol=1e-14)
        # joints by name
        for j in (2, robot.model.njoints - 1):
            jid = mujoco.mj_name2id(plant_model.model, mujoco.mjtObj.mjOBJ_JOINT, robot.model.names[j])
            assert qpos[plant_model.model.jnt_qposadr[jid]] == q[robot.model.joints[j].idx_q]


def test_frames_com_mass_matrix(plant_model):
    pm, robot = plant_model, plant_model.robot
    data = robot.model.createData()
    for q, v in random_states(robot, 5):
        d = mujoco_at(pm, q, v)
        pin.framesForwardKinematics(robot.model, data, q)
        for i, f in enumerate(robot.model.frames):  # every link frame (MuJoCo bodies are the joints' child links)
            if f.type != pin.FrameType.BODY:
                continue
            b, X = pm.body_of_frame(i)
            if X.isIdentity():  # a MuJoCo body's own frame: an independent computation
                M = data.oMf[i]
                np.testing.assert_allclose(d.xpos[b], M.translation, atol=TOL)
                np.testing.assert_allclose(d.xmat[b].reshape(3, 3), M.rotation, atol=TOL)
        np.testing.assert_allclose(d.subtree_com[pm.model.jnt_bodyid[0]], pin.centerOfMass(robot.model, data, q), atol=TOL)
        M_mj = np.zeros((pm.model.nv, pm.model.nv))
        mujoco.mj_fullM(pm.model, d, M_mj)
        M_pin = pin.crba(robot.model, data, q)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        np.testing.assert_allclose(pm.state_map.mass_matrix_from_mujoco(d.qpos, M_mj), M_pin, atol=TOL)


def test_kinetic_energy_and_bias_forces(plant_model):
    pm, robot = plant_model, plant_model.robot
    data, sm = robot.model.createData(), plant_model.state_map
    for q, v in random_states(robot, 5, seed=1):
        d = mujoco_at(pm, q, v)
        M = pin.crba(robot.model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        ke = 0.5 * v @ M @ v
        assert d.energy[1] == pytest.approx(ke, rel=TOL)  # MuJoCo's own kinetic energy
        a0 = np.zeros(robot.nv)
        a0[:3] = sm.velocity_derivative_term(d.qpos, d.qvel)
        h = pin.rnea(robot.model, data, q, v, a0)
        np.testing.assert_allclose(sm.force_from_mujoco(d.qpos, d.qfrc_bias), h, atol=TOL * max(1.0, np.abs(h).max()))
        d0 = mujoco_at(pm, q, np.zeros(robot.nv))
        g = pin.computeGeneralizedGravity(robot.model, data, q)
        np.testing.assert_allclose(sm.force_from_mujoco(d0.qpos, d0.qfrc_bias), g, atol=TOL * max(1.0, np.abs(g).max()))


def test_naive_maps_fail():
    """The test above can fail: a world-frame base velocity taken as Pinocchio's, or the
    bias force without the frame-derivative term, do not agree."""
    pm = build_plant_model(oc.robots.load("talos"))
    robot, sm = pm.robot, pm.state_map
    q, v = next(random_states(robot, 1, seed=2))
    d = mujoco_at(pm, q, v)
    data = robot.model.createData()
    M = pin.crba(robot.model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    naive = np.asarray(d.qvel)[sm._vperm]
    assert abs(0.5 * naive @ M @ naive - d.energy[1]) > 1e-3 * d.energy[1]
    assert np.abs(sm.force_from_mujoco(d.qpos, d.qfrc_bias) - pin.rnea(robot.model, data, q, v, np.zeros(robot.nv))).max() > 1e-3


def test_accelerations_map_with_frame_derivative():
    """v̇ = T qacc + Ṫ qvel: finite differences of Pinocchio's v along MuJoCo's motion."""
    pm = build_plant_model(oc.robots.load("talos"))
    sm, m = pm.state_map, pm.model
    q, v = next(random_states(pm.robot, 1, seed=3))
    d = mujoco_at(pm, q, v)
    qacc = np.random.default_rng(4).normal(size=m.nv)
    h = 1e-6
    qpos2 = d.qpos.copy()
    mujoco.mj_integratePos(m, qpos2, d.qvel, h)
    v2 = sm.v_from_mujoco(qpos2, d.qvel + h * qacc)
    np.testing.assert_allclose(sm.a_from_mujoco(d.qpos, d.qvel, qacc), (v2 - sm.v_from_mujoco(d.qpos, d.qvel)) / h, atol=1e-4)


def test_bad_models():
    pm = build_plant_model(oc.robots.load("talos"))
    with pytest.raises(InputError, match="free-flyer"):
        StateMap(pm.model, oc.robots.load("panda").model)
    spec = mujoco.MjSpec()
    spec.worldbody.add_body(name="a").add_geom(size=[0.1, 0, 0])
    with pytest.raises(InputError, match="0 free joints"):
        StateMap(spec.compile(), pm.robot.model)
