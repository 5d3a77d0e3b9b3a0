"""CentroidalMomentumTask: the momentum against the sum of the bodies' momenta about the CoM,
its rows against finite differences of the momentum along a motion, the reference in the
right-hand side, the inverse dynamics realising a momentum rate, bad input named."""

import numpy as np
import pinocchio as pin
import pytest

import occtrl as oc
from occtrl.exceptions import InputError
from occtrl.inverse_dynamics import AccelerationTask, CentroidalMomentumTask, DynamicsState, InverseDynamics, SoleContact


@pytest.fixture(scope="module")
def robot():
    return oc.robots.load("talos")


def state(robot, seed=0):
    rng = np.random.default_rng(seed)
    nv = robot.model.nv
    q = pin.integrate(robot.model, robot.q0, 0.1 * rng.standard_normal(nv))
    return q, rng.standard_normal(nv), rng.standard_normal(nv)


def bodies_momentum(robot, q, v):
    """sum_i R_i I_i w_i + m_i (p_i - c) x v_i over the bodies (world frame): no A_g."""
    model, data = robot.model, robot.model.createData()
    pin.forwardKinematics(model, data, q, v)
    c = pin.centerOfMass(model, data, q)
    L = np.zeros(3)
    for i in range(1, model.njoints):
        M, Y = data.oMi[i], model.inertias[i]
        vel = data.v[i]  # local
        R = M.rotation
        p = M.act(Y.lever)
        vp = R @ (vel.linear + np.cross(vel.angular, Y.lever))
        L += R @ (Y.inertia @ vel.angular) + Y.mass * np.cross(p - c, vp)
    return L


def test_momentum_is_the_sum_over_the_bodies(robot):
    q, v, _ = state(robot)
    task = CentroidalMomentumTask(robot)
    np.testing.assert_allclose(task.momentum(q, v), bodies_momentum(robot, q, v), atol=1e-9)


def test_rows_are_the_momentum_rate(robot):
    q, v, a = state(robot, 1)
    st = DynamicsState(robot)
    st.update(q, v)
    task = CentroidalMomentumTask(robot, damping=0.0, scale=1.0)
    A, b, err = task.rows(st)
    h = 1e-6  # d/dt L(q(t), v(t)) along q' = v, v' = a
    Lp = task.momentum(pin.integrate(robot.model, q, h * v), v + h * a)
    Lm = task.momentum(pin.integrate(robot.model, q, -h * v), v - h * a)
    np.testing.assert_allclose(A @ a - b, (Lp - Lm) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(err, np.linalg.norm(task.momentum(q, v)))
    kd, Lr, dLr = 4.0, np.array([1.0, -2.0, 0.5]), np.array([3.0, 0.0, -1.0])
    damped = CentroidalMomentumTask(robot, damping=kd, scale=2.0)
    damped.set_reference(velocity=Lr, acceleration=dLr)
    A2, b2, _ = damped.rows(st)
    np.testing.assert_allclose(2.0 * A2, A)
    np.testing.assert_allclose(2.0 * b2, b + dLr - kd * (task.momentum(q, v) - Lr), atol=1e-9)
    flat = CentroidalMomentumTask(robot, axes=(1, 1, 0), scale=1.0, damping=0.0)
    np.testing.assert_allclose(flat.rows(st)[0], A[:2])


def test_inverse_dynamics_realises_the_momentum_rate(robot):
    """Standing on both soles, a small asked momentum rate at the top level is met exactly."""
    plant = oc.sim.MujocoPlant("talos")
    soles = [SoleContact.from_sole(s, friction=0.5) for s in plant.plant_model.soles]
    task = CentroidalMomentumTask(robot, damping=0.0, axes=(1, 1, 0))
    task.set_reference(acceleration=[2.0, -3.0])
    posture = AccelerationTask(oc.ik.PostureTask(robot, plant.q0), stiffness=100.0)
    wbc = InverseDynamics(robot, soles, [[task], [posture]])
    x = plant.x
    wbc(0.0, x)
    st = DynamicsState(robot)
    st.update(x[: robot.nq], x[robot.nq :])
    A, b, _ = task.rows(st)
    np.testing.assert_allclose(A @ wbc.info.dv, b, atol=1e-6)


def test_bad_input_is_named(robot):
    with pytest.raises(InputError, match="axes"):
        CentroidalMomentumTask(robot, axes=(0, 0, 0))
    with pytest.raises(InputError, match="scale"):
        CentroidalMomentumTask(robot, scale=-1.0)
    with pytest.raises(InputError, match="damping"):
        CentroidalMomentumTask(robot, damping=[-1.0, 0.0, 0.0])
    task = CentroidalMomentumTask(robot)
    with pytest.raises(InputError, match="stiffness"):
        task.set_gains(10.0)
    with pytest.raises(InputError, match="target"):
        task.set_reference(target=np.zeros(3))
    with pytest.raises(InputError):
        task.set_reference(velocity=np.zeros(2))
