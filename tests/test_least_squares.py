"""Weighted least squares (eq. 1-6) against numpy/scipy and the closed forms."""

import numpy as np
import pytest
from scipy import stats

from occtrl.exceptions import InputError
from occtrl.models.least_squares import (
    LeastSquares,
    local_least_squares,
    parameter_covariance,
    polynomial_features,
    weighted_least_squares,
)

rng = np.random.default_rng(3)


def _data(N=60, P=4, O=3):
    X = rng.standard_normal((N, P))
    Y = X @ rng.standard_normal((P, O)) + 0.1 * rng.standard_normal((N, O))
    return X, Y


def test_unweighted_equals_lstsq():
    X, Y = _data()
    A = weighted_least_squares(X, Y)
    np.testing.assert_allclose(A, np.linalg.lstsq(X, Y, rcond=None)[0], atol=1e-12)


def test_weighted_equals_closed_form_eq5():
    X, Y = _data()
    w = rng.uniform(0.1, 2.0, X.shape[0])
    W = np.diag(w)
    ref = np.linalg.inv(X.T @ W @ X) @ X.T @ W @ Y  # eq. (5) literally
    np.testing.assert_allclose(weighted_least_squares(X, Y, w), ref, atol=1e-11)
    np.testing.assert_allclose(weighted_least_squares(X, Y, W), ref, atol=1e-11)  # full W


def test_full_weight_matrix_is_generalized_least_squares():
    X, Y = _data(N=30)
    L = rng.standard_normal((30, 30))
    W = L @ L.T + 30 * np.eye(30)
    ref = np.linalg.solve(X.T @ W @ X, X.T @ W @ Y)
    np.testing.assert_allclose(weighted_least_squares(X, Y, W), ref, atol=1e-10)


@pytest.mark.parametrize("N,P", [(40, 6), (6, 40), (12, 12)])
def test_left_and_right_forms_agree_with_ridge(N, P):
    X, Y = _data(N, P)
    w = rng.uniform(0.2, 3.0, N)
    ridge = 0.3
    left = weighted_least_squares(X, Y, w, ridge, form="left")
    right = weighted_least_squares(X, Y, w, ridge, form="right")
    np.testing.assert_allclose(left, right, atol=1e-10)
    ref = np.linalg.solve(X.T @ np.diag(w) @ X + ridge * np.eye(P), X.T @ np.diag(w) @ Y)
    np.testing.assert_allclose(left, ref, atol=1e-10)


def test_forms_agree_without_ridge_on_square_systems():
    X, Y = _data(8, 8)
    w = rng.uniform(0.5, 2.0, 8)
    np.testing.assert_allclose(
        weighted_least_squares(X, Y, w, form="left"), weighted_least_squares(X, Y, w, form="right"), atol=1e-9
    )


def test_right_form_is_minimum_norm_interpolant():
    X, Y = _data(5, 12)
    A = weighted_least_squares(X, Y, form="right")
    np.testing.assert_allclose(X @ A, Y, atol=1e-10)
    np.testing.assert_allclose(A, np.linalg.pinv(X) @ Y, atol=1e-10)


def test_polynomial_design_matrix_eq3_and_polyfit():
    t = np.linspace(-1, 2, 50)
    X = polynomial_features(t, 3)
    np.testing.assert_allclose(X, np.column_stack([np.ones_like(t), t, t**2, t**3]))
    y = np.cos(t)
    A = weighted_least_squares(X, y)
    np.testing.assert_allclose(A[::-1], np.polyfit(t, y, 3), atol=1e-10)


def test_parameter_covariance_matches_scipy_linregress():
    x = rng.uniform(0, 10, 40)
    y = 2.0 * x + 1.0 + rng.standard_normal(40)
    X = polynomial_features(x, 1)
    A = weighted_least_squares(X, y)
    C = parameter_covariance(X, y, A)
    res = stats.linregress(x, y)
    assert np.sqrt(C[1, 1]) == pytest.approx(res.stderr, rel=1e-10)
    assert np.sqrt(C[0, 0]) == pytest.approx(res.intercept_stderr, rel=1e-10)


def test_parameter_covariance_invariant_to_weight_scale_and_chapter_form():
    X, Y = _data()
    w = rng.uniform(0.1, 2.0, X.shape[0])
    A = weighted_least_squares(X, Y, w)
    C1 = parameter_covariance(X, Y, A, w)
    C2 = parameter_covariance(X, Y, A, 7.0 * w)
    np.testing.assert_allclose(C1, C2, rtol=1e-10)
    raw = parameter_covariance(X, Y, A, w, residual_scale=False)
    np.testing.assert_allclose(raw[0], np.linalg.inv(X.T @ np.diag(w) @ X), rtol=1e-10)


def test_local_least_squares_equals_one_by_one():
    X, Y = _data(50, 3, 2)
    Wk = rng.uniform(0, 1, (4, 50))
    A, _ = local_least_squares(X, Y, Wk, ridge=1e-3)
    for k in range(4):
        np.testing.assert_allclose(A[k], weighted_least_squares(X, Y, Wk[k], 1e-3), atol=1e-11)


def test_model_class_fit_predict_and_save(tmp_path):
    t = np.linspace(0, 1, 30)
    y = np.column_stack([t**2, np.sin(t)])
    m = LeastSquares(degree=2).fit(t, y)
    np.testing.assert_allclose(m.predict(t)[:, 0], t**2, atol=1e-12)
    m.save(tmp_path / "ls.npz")
    m2 = LeastSquares.load(tmp_path / "ls.npz")
    np.testing.assert_allclose(m2.predict(t), m.predict(t))


def test_bad_input():
    X, Y = _data(3, 5)
    with pytest.raises(InputError, match="samples with positive weight for 5 parameters"):
        weighted_least_squares(X, Y, form="left")
    weighted_least_squares(X, Y, ridge=1e-3, form="left")  # fine with a ridge
    X, Y = _data()
    Xn = X.copy()
    Xn[7, 2] = np.nan
    with pytest.raises(InputError, match="sample 7"):
        weighted_least_squares(Xn, Y)
    with pytest.raises(InputError, match="negative weight"):
        weighted_least_squares(X, Y, -np.ones(X.shape[0]))
    with pytest.raises(InputError, match="needs a ridge"):
        weighted_least_squares(X, Y, form="right")
    with pytest.raises(InputError):
        weighted_least_squares(X, Y, ridge=-1.0)


def test_caller_arrays_untouched():
    X, Y = _data()
    w = rng.uniform(0.1, 1, X.shape[0])
    copies = [a.copy() for a in (X, Y, w)]
    for a in (X, Y, w):
        a.setflags(write=False)
    weighted_least_squares(X, Y, w, 0.1, "right")
    parameter_covariance(X, Y, weighted_least_squares(X, Y, w), w)
    for a, c in zip((X, Y, w), copies):
        np.testing.assert_array_equal(a, c)


def test_ridge_degree_and_magnitudes_are_checked():
    # issue 15 (catalogue): ridge=None a ufunc TypeError, degree=10**9 an endless loop, data
    # at 1e160 an SVD failure or a NaN fit
    from occtrl.models.least_squares import LeastSquares

    x = np.linspace(0, 1, 20)
    for kw in (dict(ridge=None), dict(ridge="abc"), dict(degree=10**9), dict(degree=51)):
        with pytest.raises(InputError, match=next(iter(kw))):
            LeastSquares(**{"degree": 2, **kw}).fit(x, x**2)
    with pytest.raises(InputError, match="X: value"):
        weighted_least_squares(np.column_stack([np.ones(20), x]) * 1e160, x)
    with pytest.raises(InputError, match="Y: value"):
        LeastSquares(2).fit(x, x * 1e160)


def test_polynomial_features_overflow_is_named():
    # issue 15 (catalogue): x at 1e160 with degree 3 returned inf features silently
    from occtrl.models.least_squares import polynomial_features

    np.testing.assert_array_equal(polynomial_features(np.array([2.0]), 3), [[1.0, 2.0, 4.0, 8.0]])
    with pytest.raises(InputError, match="x\\^3 leaves the float64 range"):
        polynomial_features(np.array([1e160]), 3)
