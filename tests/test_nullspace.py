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
