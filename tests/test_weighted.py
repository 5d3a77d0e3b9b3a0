"""Weighted QP: the closed forms of Fig. 16 (joint-space and task-space weights)."""

import numpy as np

from occtrl.ik import LevelRows, solve_weighted
from occtrl.qp import HardConstraints, HierarchyWorkspace


def test_joint_space_weights_right_pseudoinverse():
    # dq = W J^T (J W J^T)^-1 dx (Fig. 16 middle, eq. 6)
    rng = np.random.default_rng(16)
    n = 7
    J, dx = rng.standard_normal((3, n)), rng.standard_normal(3)
    W = np.diag(rng.uniform(0.5, 2.0, n))
    dq, ok = solve_weighted([LevelRows(J, dx, np.zeros((0, n)), np.zeros(0))], [1.0], HardConstraints(n),
                            HierarchyWorkspace("daqp"), 1e-9, np.linalg.inv(W))
    ref = W @ J.T @ np.linalg.solve(J @ W @ J.T, dx)
    assert ok
    np.testing.assert_allclose(dq, ref, atol=1e-6)


def test_task_space_weights_left_pseudoinverse():
    # dq = (J^T W J)^-1 J^T W dx (Fig. 16 bottom, eq. 5), W entering through S^T S = W
    rng = np.random.default_rng(17)
    n = 4
    J, dx = rng.standard_normal((6, n)), rng.standard_normal(6)
    W = np.diag(rng.uniform(0.1, 10.0, 6))
    S = np.sqrt(W)
    dq, ok = solve_weighted([LevelRows(S @ J, S @ dx, np.zeros((0, n)), np.zeros(0))], [1.0], HardConstraints(n),
                            HierarchyWorkspace("proxqp"), 1e-12, np.eye(n))
    ref = np.linalg.solve(J.T @ W @ J, J.T @ W @ dx)
    np.testing.assert_allclose(dq, ref, atol=1e-6)


def test_soft_inequalities_and_level_weights():
    n = 2
    A = np.eye(2)
    lv0 = LevelRows(np.zeros((0, n)), np.zeros(0), np.array([[1.0, 0.0]]), np.array([0.0]))  # x0 <= 0
    lv1 = LevelRows(A, np.array([1.0, 1.0]), np.zeros((0, n)), np.zeros(0))  # wants x0 = 1
    dq, _ = solve_weighted([lv0, lv1], [100.0, 1.0], HardConstraints(n), HierarchyWorkspace("daqp"), 0.0 + 1e-12, np.eye(n))
    # min 100 s^2 + (x0 - 1)^2, x0 - s <= 0  ->  x0 = 100 / 101 * ... = 1 / 101
    np.testing.assert_allclose(dq, [1 / 101, 1.0], atol=1e-8)
