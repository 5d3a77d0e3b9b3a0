import numpy as np
import pytest

import occtrl as oc
from occtrl.ds import GMRDS, LinearMixture
from occtrl.models import gmr


def _random_joint(K=4, D=2, seed=0):
    rng = np.random.default_rng(seed)
    pri = rng.dirichlet(np.ones(K))
    mu = rng.normal(size=(K, 2 * D)) * 5
    M = rng.normal(size=(K, 2 * D, 2 * D))
    cov = M @ np.swapaxes(M, 1, 2) + 0.5 * np.eye(2 * D)
    return pri, mu, cov


def test_eq45_linear_mixture_equals_gmr():
    pri, mu, cov = _random_joint()
    lin = LinearMixture.from_joint(pri, mu, cov)
    x = np.random.default_rng(1).normal(size=(200, 2)) * 8
    ref = gmr(pri, mu, cov, x, [0, 1], [2, 3])[0]
    np.testing.assert_allclose(lin(x), ref, rtol=1e-9, atol=1e-9)
    h = gmr(pri, mu, cov, x, [0, 1], [2, 3], multimodal=True)[2].weights
    np.testing.assert_allclose(lin.weights(x), h, atol=1e-12)


def test_joint_round_trip():
    pri, mu, cov = _random_joint(seed=2)
    lin = LinearMixture.from_joint(pri, mu, cov)
    D = 2
    cond = cov[:, D:, D:] - cov[:, D:, :D] @ np.linalg.solve(cov[:, :D, :D], cov[:, :D, D:])
    p2, m2, c2 = lin.joint(cond)
    np.testing.assert_allclose(m2, mu, atol=1e-10)
    np.testing.assert_allclose(c2, cov, atol=1e-9)


def test_far_queries_regress_on_the_nearest_component():
    # far from the data the activations are a hard assignment to the component of largest
    # log pi_k + log N(x | mu_k, S_k) (scipy's log-density, a separate computation), and the
    # regression is that component's linear system A_k x + b_k (eq. 45) -- no NaN, no blend
    from scipy.special import softmax
    from scipy.stats import multivariate_normal

    pri, mu, cov = _random_joint()
    lin = LinearMixture.from_joint(pri, mu, cov)
    x = np.array([[1e4, -1e4], [1e6, 0.0], [-3e5, 2e5], [40.0, 40.0]])
    logw = np.array([np.log(p) + multivariate_normal(mu[k, :2], cov[k, :2, :2]).logpdf(x) for k, p in enumerate(pri)]).T
    h = softmax(logw, axis=1)
    np.testing.assert_allclose(lin.weights(x), h, atol=1e-12)
    k = np.argmax(logw, axis=1)
    assert (h[np.arange(3), k[:3]] == 1.0).all()  # the three far queries: one component each
    A = cov[:, 2:, :2] @ np.linalg.inv(cov[:, :2, :2])
    b = mu[:, 2:] - np.einsum("kij,kj->ki", A, mu[:, :2])
    expected = np.einsum("nk,kij,nj->ni", h, A, x) + h @ b
    np.testing.assert_allclose(lin(x), expected, rtol=1e-9)


def test_gmr_ds_fits_lasa_and_matches_the_gmm_regression():
    d = oc.data.lasa("Sine")
    m = GMRDS(n_components=6, subsample=10).fit(d[:4])
    X = np.vstack([x.x for x in d[4:]])[::20]
    Vd = np.vstack([x.derivative(1) for x in d[4:]])[::20]
    np.testing.assert_allclose(m.f(X), gmr(m.priors_, m.means_, m.covariances_, X, [0, 1], [2, 3])[0], rtol=1e-9, atol=1e-9)
    # far better than the zero-velocity predictor on held-out demos
    assert np.sqrt(np.mean((m.f(X) - Vd) ** 2)) < 0.3 * np.sqrt(np.mean(Vd**2))
    with pytest.raises(NotImplementedError):
        m.energy(X)


def test_settings_are_checked_without_int():
    # issue 15 (catalogue): n_components=None / subsample="abc" reached int()
    from occtrl.exceptions import InputError

    for kw in (dict(n_components=None), dict(n_components=0), dict(subsample="abc"), dict(subsample=10**30), dict(reg=np.nan)):
        with pytest.raises(InputError, match=next(iter(kw))):
            GMRDS(**kw)
