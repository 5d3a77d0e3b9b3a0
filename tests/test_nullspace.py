"""Nullspace projection (eq. 71-73), damped pseudo-inverses, generalized projectors."""

import numpy as np
import scipy.linalg as sl
from ik_support import lexicographic_reference

from occtrl.ik import LevelRows, damped_pinv_svd, generalized_projector, solve_nullspace


def test_generalized_projector_limits():
    rng = np.random.default_rng(12)
    J1, J2 = rng.standard_normal((2, 7)), rng.standard_normal((3, 7))
    N = sl.null_space(np.vstack([J1, J2]))
    np.testing.assert_allclose(generalized_projector([J1, J2], [1.0, 1.0]), N @ N.T, atol=1e-12)  # strict
    np.testing.assert_allclose(generalized_projector([J1, J2], [0.0, 0.0]), np.eye(7), atol=1e-14)  # none
    N1 = sl.null_space(J1)
    np.testing.assert_allclose(generalized_projector([J1, J2], [1.0, 0.0]), N1 @ N1.T, atol=1e-12)
    # continuous in alpha
    P = [generalized_projector([J1, J2], [1.0, a]) for a in np.linspace(0, 1, 101)]
    assert max(np.abs(P[i + 1] - P[i]).max() for i in range(100)) < 0.02


def test_damped_pinv_is_tikhonov():
    rng = np.random.default_rng(13)
    M = rng.standard_normal((3, 6))
    pinv, basis = damped_pinv_svd(M, 1e-2)
    np.testing.assert_allclose(pinv, M.T @ np.linalg.inv(M @ M.T + 1e-2 * np.eye(3)), atol=1e-12)
    assert basis.shape == (3, 6)


def test_matches_exact_lexicographic_reference():
    rng = np.random.default_rng(14)
    n = 9
    As = [rng.standard_normal((m, n)) for m in (3, 4, 5)]
    bs = [rng.standard_normal(m) for m in (3, 4, 5)]
    levels = [LevelRows(A, b, np.zeros((0, n)), np.zeros(0)) for A, b in zip(As, bs)]
    inf = np.full(n, np.inf)
    dq, sat = solve_nullspace(levels, -inf, inf, 1e-14, np.eye(n))
    ref = lexicographic_reference(As, bs, n)
    for lv in levels[:2]:
        np.testing.assert_allclose(lv.residual(dq), lv.residual(ref), atol=1e-7)
    assert sat == []
    # all priorities 1 = the plain projection
    dq2, _ = solve_nullspace(levels, -inf, inf, 1e-14, np.eye(n), priorities=np.ones((3, 3)))
    np.testing.assert_allclose(dq2, dq, atol=1e-8)


def test_saturation_keeps_bounds():
    rng = np.random.default_rng(15)
    n = 8
    levels = [LevelRows(rng.standard_normal((3, n)), 5 * rng.standard_normal(3), np.zeros((0, n)), np.zeros(0))]
    lb, ub = -0.2 * np.ones(n), 0.2 * np.ones(n)
    dq, sat = solve_nullspace(levels, lb, ub, 1e-10, np.eye(n))
    assert np.all(dq >= lb) and np.all(dq <= ub) and len(sat) > 0
    free = np.setdiff1d(np.arange(n), sat)
    # the task is solved as well as it can with the saturated joints fixed
    A, b = levels[0].A, levels[0].b
    best = np.linalg.lstsq(A[:, free], b - A[:, sat] @ dq[sat], rcond=None)[0]
    np.testing.assert_allclose(A @ dq - b, A[:, free] @ best + A[:, sat] @ dq[sat] - b, atol=1e-6)


def test_undamped_pinv_ignores_round_off_directions():
    # a rank-deficient matrix: the third singular value is round-off
    rng = np.random.default_rng(3)
    U, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    V, _ = np.linalg.qr(rng.normal(size=(5, 5)))
    M = (U * np.array([2.0, 0.5, 1e-17])) @ V[:3]
    pinv, basis = damped_pinv_svd(M, 0.0)
    np.testing.assert_allclose(pinv, np.linalg.pinv(M, rcond=1e-9), atol=1e-10)
    assert basis.shape[0] == 2


def test_damped_pinv_svd_checks_its_inputs():
    # issue 15 (catalogue): None gave a LinAlgError, inf entries a NaN inverse, damping="abc"
    # a raw TypeError
    import pytest

    from occtrl.exceptions import InputError

    for M in (None, "abc", np.array([[np.inf, 0.0], [0.0, 1.0]]), np.ones(3)):
        with pytest.raises(InputError, match="M"):
            damped_pinv_svd(M, 1e-6)
    for damping in (None, "abc", np.nan, -1.0):
        with pytest.raises(InputError, match="damping"):
            damped_pinv_svd(np.eye(2), damping)


def _row_level(A, b, damping=0.0):
    A = np.atleast_2d(np.asarray(A, dtype=float))
    return LevelRows(A, np.atleast_1d(np.asarray(b, dtype=float)), np.zeros((0, A.shape[1])), np.zeros(0), damping)


def test_saturation_by_hand_on_both_sides():
    # x1 + x2 + x3 = 3: min-norm [1, 1, 1]; x1 <= 0.5 fixes x1, the other two share 2.5.
    # Mirrored for the lower bound. A violation of 0.5 is far above the default tol.
    lv = _row_level([[1.0, 1.0, 1.0]], 3.0)
    dq, sat = solve_nullspace([lv], np.full(3, -2.0), np.array([0.5, 2.0, 2.0]), 0.0, np.eye(3))
    np.testing.assert_allclose(dq, [0.5, 1.25, 1.25], atol=1e-14)
    assert sat == [0]
    dq, sat = solve_nullspace([_row_level([[1.0, 1.0, 1.0]], -3.0)], np.array([-2.0, -0.5, -2.0]), np.full(3, 2.0), 0.0, np.eye(3))
    np.testing.assert_allclose(dq, [-1.25, -0.5, -1.25], atol=1e-14)
    assert sat == [1]


def test_saturation_in_successive_rounds_keeps_earlier_joints_fixed():
    # round 1 fixes x1 = 0.5 (others 1.25), round 2 x2 = 1.1 (x3 = 1.4), round 3 x3 = 1.3
    lv = _row_level([[1.0, 1.0, 1.0]], 3.0)
    lo = np.full(3, -5.0)
    dq, sat = solve_nullspace([lv], lo, np.array([0.5, 1.1, 2.0]), 0.0, np.eye(3))
    np.testing.assert_allclose(dq, [0.5, 1.1, 1.4], atol=1e-14)
    assert sat == [0, 1]
    dq, sat = solve_nullspace([lv], lo, np.array([0.5, 1.1, 1.3]), 0.0, np.eye(3))  # nv rounds
    np.testing.assert_allclose(dq, [0.5, 1.1, 1.3], atol=1e-14)
    assert sat == [0, 1, 2]


def test_saturation_tolerance_is_strict_and_final_clip_is_in_place():
    # dq = [b, 0] exactly (the SVD of [1, 0] is exact); a joint on its bound is not saturated,
    # one exactly tol past it is not either, and the final clip puts it back on the bound
    lo, hi = np.array([0.0, -1.0]), np.array([1.0, 0.0])
    for b, expect in [(-0.25, [0.0, 0.0]), (1.25, [1.0, 0.0]), (-0.125, [0.0, 0.0]), (0.5, [0.5, 0.0])]:
        dq, sat = solve_nullspace([_row_level([[1.0, 0.0]], b)], lo, hi, 0.0, np.eye(2), tol=0.25)
        np.testing.assert_array_equal(dq, expect)
        assert sat == []
    dq, sat = solve_nullspace([_row_level([[1.0, 0.0]], -0.375)], lo, hi, 0.0, np.eye(2), tol=0.25)
    np.testing.assert_array_equal(dq, [0.0, 0.0])
    assert sat == [0]


def test_empty_levels_are_skipped_and_level_damping_adds():
    rng = np.random.default_rng(4)
    n = 5
    A1, b1, A3, b3 = rng.standard_normal((1, n)), rng.standard_normal(1), rng.standard_normal((2, n)), rng.standard_normal(2)
    inf = np.full(n, np.inf)
    with_empty = [_row_level(A1, b1), LevelRows.empty(n), _row_level(A3, b3)]
    dq, _ = solve_nullspace(with_empty, -inf, inf, 0.0, np.eye(n))
    ref = lexicographic_reference([A1, A3], [b1, b3], n)
    np.testing.assert_allclose(dq, ref, atol=1e-10)
    # one level: dq = A' (A A' + (lambda + lambda_level) I)^-1 b (Tikhonov, closed form)
    dq, _ = solve_nullspace([_row_level(A3, b3, damping=0.3)], -inf, inf, 0.1, np.eye(n))
    np.testing.assert_allclose(dq, A3.T @ np.linalg.solve(A3 @ A3.T + 0.4 * np.eye(2), b3), atol=1e-12)


def test_pinv_rank_threshold_is_relative_above_one_absolute_below():
    # threshold rank_tol * max(1, s_max)
    pinv, basis = damped_pinv_svd(np.diag([3.0, 2e-9]), 0.0, rank_tol=1e-9)  # 2e-9 < 3e-9: dropped
    np.testing.assert_allclose(pinv, np.diag([1 / 3.0, 0.0]), atol=1e-15)
    assert basis.shape == (1, 2)
    pinv, basis = damped_pinv_svd(np.diag([1.5, 1.8e-9]), 0.0, rank_tol=1e-9)  # 1.8e-9 > 1.5e-9: kept
    np.testing.assert_allclose(pinv, np.diag([1 / 1.5, 1 / 1.8e-9]), rtol=1e-12)
    assert basis.shape == (2, 2)
    # zero singular values are never inverted, even with rank_tol = 0
    pinv, basis = damped_pinv_svd(np.zeros((2, 3)), 0.0, rank_tol=0.0)
    np.testing.assert_array_equal(pinv, np.zeros((3, 2)))
    assert basis.shape == (0, 3)
    pinv, basis = damped_pinv_svd(np.zeros((0, 3)), 0.0)
    assert pinv.shape == (3, 0) and basis.shape == (0, 3)


def test_generalized_projector_by_hand():
    # decreasing alpha first: b1 = [1, 1]/sqrt2 (alpha 1), then the rest of [1, 0]: [1, -1]/sqrt2 (0.5)
    b1, b2 = np.array([1.0, 1.0]) / np.sqrt(2), np.array([1.0, -1.0]) / np.sqrt(2)
    P = generalized_projector([np.array([[1.0, 0.0]]), np.array([[1.0, 1.0]])], [0.5, 1.0])
    np.testing.assert_allclose(P, np.eye(2) - np.outer(b1, b1) - 0.5 * np.outer(b2, b2), atol=1e-15)
    # a dependent row is skipped, the rows after it are still used; exact dependence with tol 0
    rows = [np.array([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 1.0, 0.0]])]
    np.testing.assert_array_equal(generalized_projector(rows, [1.0], tol=0.0), np.diag([0.0, 0.0, 1.0]))
    assert generalized_projector([], []).shape == (0, 0)


def test_generalized_projector_dependence_threshold():
    # remainder below tol * max(1, |r|) is dependent: relative for long rows, absolute for short
    long_rows = [np.array([[1000.0, 0.0], [1000.0, 5e-7]])]  # remainder 5e-7 <= 1e-9 * 1000
    np.testing.assert_allclose(generalized_projector(long_rows, [1.0]), np.diag([0.0, 1.0]), atol=1e-15)
    short_rows = [np.array([[1.0, 0.0], [1.0, 1.5e-9]])]  # remainder 1.5e-9 > 1e-9 * 1
    np.testing.assert_allclose(generalized_projector(short_rows, [1.0]), np.zeros((2, 2)), atol=1e-15)
