"""Task weights: scalar, diagonal and full precision (minimal intervention)."""

import numpy as np
import pytest

import occtrl as oc
from occtrl.exceptions import InputError
from occtrl.ik import ComTask, RobotState, weight_sqrt


def test_weight_sqrt_factors():
    rng = np.random.default_rng(8)
    L = rng.standard_normal((3, 3))
    for w in (2.0, np.array([1.0, 4.0, 0.0]), L @ L.T, np.diag([1.0, 0.0, 0.0])):
        S = weight_sqrt(w, 3, "t")
        W = np.diag(w) if np.ndim(w) == 1 else (w * np.eye(3) if np.ndim(w) == 0 else w)
        np.testing.assert_allclose(S.T @ S, W, atol=1e-12)
    for bad in (-1.0, np.ones((2, 2)), np.array([[1.0, 2.0, 0], [0, 1, 0], [0, 0, 1]]), -np.eye(3)):
        with pytest.raises(InputError):
            weight_sqrt(bad, 3, "t")


def test_full_precision_weights_rows():
    # a Reference's precision Q_t as task weight: rows S J with S^T S = Q (zero = free)
    robot = oc.robots.load("talos")
    Q = np.array([[4.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
    task = ComTask(robot, target=robot.com(robot.q0) + 0.01, weight=Q, gain=0.5)
    st = RobotState(robot)
    st.update(robot.q0)
    A, b = task.rows(st)
    J, e = task.compute_jacobian(st), task.compute_error(st)
    np.testing.assert_allclose(A.T @ A, J.T @ Q @ J, atol=1e-12)
    np.testing.assert_allclose(A.T @ b, -0.5 * J.T @ Q @ e, atol=1e-14)
    with pytest.raises(InputError):
        ComTask(robot, gain=0.0)
