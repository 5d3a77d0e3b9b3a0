"""LWR (eq. 7-10): limits against global polynomial fits, recursive = batch."""

import numpy as np
import pytest

from occtrl.exceptions import InputError
from occtrl.models.basis import RadialBasis
from occtrl.models.least_squares import weighted_least_squares
from occtrl.models.lwr import LWR

rng = np.random.default_rng(1)
x = np.linspace(0, 1, 300)
Y = np.column_stack([np.sin(6 * x), np.cos(3 * x) + x]) + 0.01 * rng.standard_normal((300, 2))


@pytest.mark.parametrize("degree", [0, 1, 3, 6])
def test_one_basis_equals_global_polynomial_fit(degree):
    m = LWR(n_basis=1, degree=degree, ridge=0.0).fit(x, Y)
    ref = np.column_stack([np.polyval(np.polyfit(x, Y[:, j], degree), x) for j in range(2)])
    np.testing.assert_allclose(m.predict(x), ref, atol=1e-9)


def test_local_models_are_weighted_least_squares_eq9():
    m = LWR(n_basis=6, degree=1, normalized=False, ridge=0.0).fit(x, Y)
    phi = m.basis_(x)
    for k in range(6):
        c = m.basis_.centers[k, 0]
        Xk = np.column_stack([np.ones_like(x), x - c])
        np.testing.assert_allclose(m.coef_[k], weighted_least_squares(Xk, Y, phi[:, k]), atol=1e-10)
    # eq. (10) with the rescaled weights
    phin = phi / phi.sum(1, keepdims=True)
    pred = sum(phin[:, [k]] * (np.column_stack([np.ones_like(x), x - m.basis_.centers[k, 0]]) @ m.coef_[k]) for k in range(6))
    np.testing.assert_allclose(m.predict(x), pred, atol=1e-12)


def test_many_local_lines_fit_better_than_few():
    errs = [np.sqrt(np.mean((LWR(n_basis=k, degree=1).fit(x, Y).predict(x) - Y) ** 2)) for k in (2, 5, 20)]
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 0.02


@pytest.mark.parametrize("normalized", [True, False])
def test_recursive_equals_batch(normalized):
    kw = dict(n_basis=8, degree=2, normalized=normalized, ridge=1e-4, input_range=(0.0, 1.0))
    batch = LWR(**kw).fit(x, Y)
    perm = rng.permutation(x.size)
    rec = LWR(**kw)
    for chunk in np.array_split(perm, 7):
        rec.partial_fit(x[chunk], Y[chunk])
    np.testing.assert_allclose(rec.coef_, batch.coef_, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(rec.predict(x), batch.predict(x), atol=1e-8)
    # continuing after a batch fit gives the batch fit of all data
    half = LWR(**kw).fit(x[:150], Y[:150]).partial_fit(x[150:], Y[150:])
    np.testing.assert_allclose(half.coef_, batch.coef_, rtol=1e-6, atol=1e-8)


def test_forgetting_factor_equals_exponentially_weighted_batch():
    lam = 0.98
    kw = dict(n_basis=4, degree=1, ridge=1e-3, input_range=(0.0, 1.0))
    xs, ys = x[::3], Y[::3]
    rec = LWR(**kw).partial_fit(xs, ys, forgetting=lam)
    phi = RadialBasis.cover(4, 0, 1, 0.5, normalized=True)(xs)
    for k in range(4):
        c = rec.basis_.centers[k, 0]
        Xk = np.column_stack([np.ones_like(xs), xs - c])
        later = np.cumsum(phi[::-1, k])[::-1] - phi[:, k]  # sum of the later weights
        w = phi[:, k] * lam**later
        prior = 1e-3 * lam ** phi[:, k].sum()
        ref = np.linalg.solve(Xk.T @ (Xk * w[:, None]) + prior * np.eye(2), Xk.T @ (ys * w[:, None]))
        np.testing.assert_allclose(rec.coef_[k], ref, rtol=1e-6, atol=1e-8)


def test_tracks_a_changing_function_with_forgetting():
    kw = dict(n_basis=10, degree=1, ridge=1e-3, input_range=(0.0, 1.0))
    new = np.sin(6 * x) + 1.0
    target = LWR(**kw).fit(x, new).predict(x)
    errs = {}
    order = np.concatenate([rng.permutation(x.size) for _ in range(4)])  # no recency bias in x
    for lam in (1.0, 0.97):
        m = LWR(**kw).partial_fit(x, np.sin(6 * x))
        m.partial_fit(x[order], new[order], forgetting=lam)
        errs[lam] = np.abs(m.predict(x) - target).max()
    assert errs[0.97] < 0.3 * errs[1.0]


def test_save_load(tmp_path):
    m = LWR(n_basis=5, degree=2).fit(x, Y)
    m.save(tmp_path / "lwr.npz")
    m2 = LWR.load(tmp_path / "lwr.npz")
    np.testing.assert_allclose(m2.predict(x), m.predict(x))


def test_bad_input_and_no_mutation():
    with pytest.raises(InputError, match="positive weight"):
        LWR(n_basis=3, degree=5, ridge=0.0, normalized=True).fit(x[:4], Y[:4])
    xn = x.copy()
    xn[3] = np.nan
    with pytest.raises(InputError, match="sample 3"):
        LWR().fit(xn, Y)
    with pytest.raises(InputError, match="input_range"):
        LWR().partial_fit(x, Y)
    with pytest.raises(InputError, match="forgetting"):
        LWR(input_range=(0, 1)).partial_fit(x, Y, forgetting=1.5)
    xc, yc = x.copy(), Y.copy()
    xc.setflags(write=False)
    LWR(n_basis=4).fit(xc, yc)
    np.testing.assert_array_equal(xc, x)
    np.testing.assert_array_equal(yc, Y)


def test_inputs_beyond_1e150_are_named():
    # issue 15 (catalogue): LWR fit/predict at 1e160 returned NaN silently
    x = np.linspace(0, 1, 30)
    with pytest.raises(InputError, match="y: value"):
        LWR(5).fit(x, np.sin(x) * 1e160)
    model = LWR(5).fit(x, np.sin(x))
    with pytest.raises(InputError, match="x: value"):
        model.predict(np.array([0.5, 1e160]))
    with pytest.raises(InputError, match="ridge"):
        LWR(5, ridge="abc")
