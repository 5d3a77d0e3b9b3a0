"""Tasks at acceleration level: the rows give the commanded error dynamics
ë = ẍ_ref - K_d (ė - ẋ_ref) - K_p e, checked by finite differences of the task error along
the motion they command (Talos); gains and references."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from ik_support import random_configuration

import occtrl as oc
from occtrl.exceptions import InputError
from occtrl.ik import ComTask, FrameTask, PostureTask, SupportPolygonTask
from occtrl.inverse_dynamics import AccelerationTask, DynamicsState, critical_damping


@pytest.fixture(scope="module")
def robot():
    return oc.robots.load("talos")


def error_derivatives(task, robot, q, v, a, h=1e-4):
    """(e, ė, ë) at t = 0 along q(t) = q ⊕ (t v + t²/2 a), by central differences."""
    st = DynamicsState(robot)
    es = []
    for t in (-h, 0.0, h):
        st.update(pin.integrate(robot.model, q, t * v + 0.5 * t * t * a), v + t * a)
        es.append(np.array(task.compute_error(st)))
    em, e0, ep = es
    return e0, (ep - em) / (2 * h), (ep - 2 * e0 + em) / (h * h)


def makers(robot):
    R = pin.exp3(np.array([0.1, -0.2, 0.3]))
    return {
        "com": lambda: ComTask(robot, target=robot.com(robot.q0) + [0.02, -0.01, 0.03]),
        "hand pose": lambda: _with_target(FrameTask(robot, "right_hand"), pin.SE3(R, np.array([0.3, -0.3, 1.0]))),
        "hand position": lambda: _with_target(FrameTask(robot, "left_hand", mask="position"), np.array([0.3, 0.3, 0.9])),
        "posture": lambda: PostureTask(robot),
    }


def _with_target(task, target):
    task.set_target(target)
    return task


@pytest.mark.parametrize("name", ["com", "hand pose", "hand position", "posture"])
@pytest.mark.parametrize("full_gains", [False, True])
def test_rows_command_the_error_dynamics(robot, name, full_gains):
    rng = np.random.default_rng(len(name) + 10 * full_gains)
    task = makers(robot)[name]()
    dim = task.dim
    if full_gains:  # a non-symmetric stiffness with its own damping (as LQT gains are)
        kp = 50.0 * np.eye(dim) + 10.0 * rng.standard_normal((dim, dim))
        kd = 12.0 * np.eye(dim) + 2.0 * rng.standard_normal((dim, dim))
    else:
        kp, kd = rng.uniform(10, 100, dim), None
    acc = AccelerationTask(task, stiffness=kp, damping=kd)
    xd, xdd = rng.standard_normal(dim), rng.standard_normal(dim)
    acc.set_reference(velocity=xd, acceleration=xdd)
    for _ in range(2):
        q = random_configuration(robot, rng, shrink=0.5)
        v = 0.5 * rng.standard_normal(robot.nv)
        st = DynamicsState(robot)
        st.update(q, v)
        A, b, enorm = acc.rows(st)
        a = np.linalg.lstsq(A, b, rcond=None)[0]  # A has full row rank: the rows hold exactly
        np.testing.assert_allclose(A @ a, b, atol=1e-8 * (1 + np.abs(b).max()))
        e, ed, edd = error_derivatives(task, robot, q, v, a)
        assert enorm == pytest.approx(np.linalg.norm(e))
        KP = np.diag(acc.stiffness) if acc.stiffness.ndim == 1 else acc.stiffness
        KD = np.diag(acc.damping) if acc.damping.ndim == 1 else acc.damping
        want = xdd - KD @ (ed - xd) - KP @ e
        np.testing.assert_allclose(edd, want, atol=2e-4 * (1 + np.abs(want).max()))


def test_weighted_rows(robot):
    W = np.diag([1.0, 4.0, 9.0])
    task = ComTask(robot, weight=W)
    plain = AccelerationTask(ComTask(robot), stiffness=30.0)
    acc = AccelerationTask(task, stiffness=30.0)
    st = DynamicsState(robot)
    st.update(np.array(robot.q0), np.full(robot.nv, 0.1))
    task.set_target(robot.com(robot.q0) + 0.01)
    plain.task.set_target(robot.com(robot.q0) + 0.01)
    (A, b, _), (A1, b1, _) = acc.rows(st), plain.rows(st)
    np.testing.assert_allclose(A, np.sqrt(W) @ A1)
    np.testing.assert_allclose(b, np.sqrt(W) @ b1)


def test_gains(robot):
    acc = AccelerationTask(ComTask(robot), stiffness=100.0)
    np.testing.assert_allclose(acc.damping, [20.0] * 3)
    rng = np.random.default_rng(0)
    L = rng.standard_normal((3, 3))
    K = L @ L.T + np.eye(3)
    D = critical_damping(K)
    np.testing.assert_allclose(D @ D / 4.0, K, atol=1e-12)  # each mode critically damped
    np.testing.assert_allclose(D, D.T)
    with pytest.raises(InputError, match="non-symmetric"):
        acc.set_gains(K + np.triu(np.ones((3, 3)), 1))
    with pytest.raises(InputError, match="shape"):
        acc.set_gains(np.ones(4))
    with pytest.raises(InputError, match=">= 0"):
        acc.set_gains(-np.ones(3))
    with pytest.raises(InputError, match="reference velocity"):
        acc.set_reference(velocity=np.ones(2))
    acc.set_reference(target=[0.0, 0.0, 1.0])
    np.testing.assert_array_equal(acc.task.target, [0.0, 0.0, 1.0])


def test_only_equality_tasks_with_a_drift(robot):
    with pytest.raises(InputError, match="inequality"):
        AccelerationTask(SupportPolygonTask(robot))
    with pytest.raises(InputError, match="Task"):
        AccelerationTask("com")
