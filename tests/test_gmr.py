"""Tests of occtrl.models.gmr (closed-form conditioning, numerical integration, the gmr package)."""

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from occtrl.exceptions import InputError
from occtrl.models import GMM, gmr

rng = np.random.default_rng(0)


def _spd(k, d):
    A = rng.normal(size=(k, d, d))
    return A @ np.swapaxes(A, 1, 2) + 0.3 * np.eye(d)


def test_one_component_is_gaussian_conditioning():
    D = 5
    mu = rng.normal(size=D)
    S = _spd(1, D)[0]
    i, o = [4, 1], [0, 2, 3]
    x = rng.normal(size=(7, 2))
    mean, cov = gmr([1.0], mu[None], S[None], x, i, o)
    G = S[np.ix_(o, i)] @ np.linalg.inv(S[np.ix_(i, i)])
    np.testing.assert_allclose(mean, mu[o] + (x - mu[i]) @ G.T, rtol=1e-12)
    np.testing.assert_allclose(cov, np.broadcast_to(S[np.ix_(o, o)] - G @ S[np.ix_(i, o)], (7, 3, 3)), rtol=1e-11, atol=1e-13)


def test_conditional_moments_by_numerical_integration():
    # a known 2-D mixture p(t, x): E[x | t] and Var[x | t] by quadrature on x
    priors = np.array([0.3, 0.5, 0.2])
    means = np.array([[0.0, 1.0], [1.0, -1.0], [2.0, 0.5]])
    covs = np.array([[[0.3, 0.2], [0.2, 0.5]], [[0.4, -0.1], [-0.1, 0.2]], [[0.2, 0.0], [0.0, 0.8]]])
    t = np.linspace(-0.5, 2.5, 13)
    mean, cov = gmr(priors, means, covs, t, [0], [1])
    xs = np.linspace(-8, 8, 8001)
    for n, tn in enumerate(t):
        pts = np.column_stack([np.full_like(xs, tn), xs])
        p = sum(priors[k] * multivariate_normal(means[k], covs[k]).pdf(pts) for k in range(3))
        m = np.trapezoid(xs * p, xs) / np.trapezoid(p, xs)
        v = np.trapezoid((xs - m) ** 2 * p, xs) / np.trapezoid(p, xs)
        np.testing.assert_allclose(mean[n, 0], m, rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(cov[n, 0, 0], v, rtol=1e-7)


def test_fitted_gmm_recovers_conditional_mean_of_known_gmm():
    true = GMM.from_params([0.4, 0.6], [[0.0, 0.0, 1.0], [3.0, 2.0, -1.0]],
                           [[[1.0, 0.6, 0.2], [0.6, 1.0, 0.0], [0.2, 0.0, 0.5]],
                            [[1.0, -0.5, 0.3], [-0.5, 0.8, 0.1], [0.3, 0.1, 0.6]]])
    X = true.sample(20000, random_state=1)
    fit = GMM(2, random_state=0, max_iter=200).fit(X)
    q = np.linspace(-1.0, 4.0, 21)
    m_true, c_true = true.regress(q, [0], [1, 2])
    m_fit, c_fit = fit.regress(q, [0], [1, 2])
    np.testing.assert_allclose(m_fit, m_true, atol=0.05)
    np.testing.assert_allclose(c_fit, c_true, atol=0.05)


def test_means_equal_gmr_package():
    import gmr as gmr_pkg

    K, D = 4, 4
    priors = rng.dirichlet(np.ones(K))
    means = rng.normal(size=(K, D))
    covs = _spd(K, D)
    x = rng.normal(size=(50, 2))
    ours, _ = gmr(priors, means, covs, x, [0, 1], [2, 3])
    peer = gmr_pkg.GMM(n_components=K, priors=priors, means=means, covariances=covs).predict(np.array([0, 1]), x)
    np.testing.assert_allclose(ours, peer, rtol=1e-10, atol=1e-12)


def test_multimodal_and_far_queries():
    priors = np.array([0.5, 0.5])
    means = np.array([[0.0, -2.0], [0.0, 2.0]])
    covs = np.array([np.eye(2) * 0.1] * 2)
    mean, cov, mix = gmr(priors, means, covs, [0.0, 1e6], [0], [1], multimodal=True)
    np.testing.assert_allclose(mix.weights.sum(1), 1.0)
    np.testing.assert_allclose(mix.means[0, :, 0], [-2.0, 2.0])
    np.testing.assert_allclose(mean[0], [0.0], atol=1e-12)
    np.testing.assert_allclose(cov[0, 0, 0], 0.1 + 4.0)  # law of total variance
    assert np.isfinite(mean).all() and np.isfinite(cov).all()


def test_per_query_mixtures():
    K, D, N = 3, 3, 6
    priors = rng.dirichlet(np.ones(K))
    means = rng.normal(size=(N, K, D))
    covs = np.stack([_spd(K, D) for _ in range(N)])
    x = rng.normal(size=(N, 1))
    mean, cov = gmr(priors, means, covs, x, [0], [1, 2])
    for n in range(N):
        m1, c1 = gmr(priors, means[n], covs[n], x[n:n + 1], [0], [1, 2])
        np.testing.assert_allclose(mean[n], m1[0], rtol=1e-12)
        np.testing.assert_allclose(cov[n], c1[0], rtol=1e-12)
    with pytest.raises(InputError, match="per-query"):
        gmr(priors, means, covs, x[:2], [0], [1, 2])


def test_bad_dims():
    means = np.zeros((1, 3))
    covs = np.eye(3)[None]
    with pytest.raises(InputError, match="overlap"):
        gmr([1.0], means, covs, [[0.0]], [0], [0, 1])
    with pytest.raises(InputError, match="out of range"):
        gmr([1.0], means, covs, [[0.0]], [0], [3])
    with pytest.raises(InputError, match="repeated"):
        gmr([1.0], means, covs, [[0.0, 1.0]], [0, 0], [1])
    with pytest.raises(InputError, match="non-finite"):
        gmr([1.0], means, covs, [[np.nan]], [0], [1])


def test_bad_priors_are_named():
    means, covs = np.zeros((2, 2)), np.broadcast_to(np.eye(2), (2, 2, 2))
    q = np.zeros(3)
    with pytest.raises(InputError, match="priors: weights must be finite and non-negative"):
        gmr(np.array([np.nan, 1.0]), means, covs, q, [0], [1])
    with pytest.raises(InputError, match="priors: weights must be finite and non-negative"):
        gmr(np.array([-0.5, 1.0]), means, covs, q, [0], [1])
    with pytest.raises(InputError, match="priors: every row of weights needs a positive sum"):
        gmr(np.zeros(2), means, covs, q, [0], [1])
    with pytest.raises(InputError, match="3 queries"):
        gmr(np.ones((2, 2)), means, covs, q, [0], [1])
    with pytest.raises(InputError, match="must be finite"):
        gmr(np.ones(2), np.full((2, 2), np.nan), covs, q, [0], [1])
    # one zero prior is a valid mixture: the other component alone
    m, c = gmr(np.array([0.0, 1.0]), np.array([[0.0, 5.0], [0.0, -1.0]]), covs, q, [0], [1])
    np.testing.assert_allclose(m[:, 0], -1.0)
    np.testing.assert_allclose(c[:, 0, 0], 1.0)


def test_non_pd_input_block_and_far_queries_are_named():
    # issue 15 (catalogue): an indefinite or zero covariance gave a raw LinAlgError, queries at
    # 1e160 NaN outputs
    means = np.array([[0.0, 0.0], [1.0, 2.0]])
    covs = np.stack([np.eye(2)] * 2)
    for bad in (covs - 3 * np.eye(2), np.zeros_like(covs)):
        with pytest.raises(InputError, match="not positive definite"):
            gmr(np.array([0.5, 0.5]), means, bad, np.linspace(0, 1, 4), [0], [1])
    with pytest.raises(InputError, match="x_in: value"):
        gmr(np.array([0.5, 0.5]), means, covs, np.array([0.0, 1e160]), [0], [1])
