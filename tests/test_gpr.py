"""GPR: posterior against scikit-learn, marginal likelihood and its gradient, samples."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process import kernels as skk

import occtrl as oc
from occtrl.exceptions import InputError, NotFittedError
from occtrl.models import GPR
from occtrl.models.kernels import RBF, Constant, Periodic, White


@pytest.fixture(autouse=True, scope="module")
def _one_blas_thread():
    """Small dense problems: BLAS threads only add hand-off latency (scikit-learn too)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # only slower without it
        yield
        return
    with threadpool_limits(1, user_api="blas"):
        yield


def make_data(n: int = 40, outputs: int = 2, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = rng.uniform(0.0, 5.0, (n, 1))
    Y = np.c_[np.sin(2 * X[:, 0]), np.cos(X[:, 0])][:, :outputs] + 0.1 * rng.standard_normal((n, outputs))
    return X, Y


Xs = np.linspace(-1.0, 6.0, 25)[:, None]

FIXED = [
    (Constant(1.3) * RBF(0.7), skk.ConstantKernel(1.3) * skk.RBF(0.7)),
    (Constant(0.8) * Periodic(1.1, 3.0) + White(0.05), skk.ConstantKernel(0.8) * skk.ExpSineSquared(1.1, 3.0) + skk.WhiteKernel(0.05)),
    (2.0 * RBF(1.5) * Periodic(0.9, 2.0), 2.0 * skk.RBF(1.5) * skk.ExpSineSquared(0.9, 2.0)),
]


@pytest.mark.parametrize("outputs", [1, 2])
@pytest.mark.parametrize("ours, peer", FIXED, ids=[repr(k) for k, _ in FIXED])
def test_posterior_equals_scikit_learn(ours, peer, outputs: int) -> None:
    X, Y = make_data(outputs=outputs)
    Y = Y[:, 0] if outputs == 1 else Y
    noise = 0.02
    gpr = GPR(ours, noise=noise, optimize=False).fit(X, Y)
    sk = GaussianProcessRegressor(peer, alpha=noise + gpr.jitter, optimizer=None).fit(X, Y)
    mean, cov = gpr.predict(Xs, return_cov=True)
    mean_sk, cov_sk = sk.predict(Xs, return_cov=True)
    assert mean.shape == mean_sk.shape
    np.testing.assert_allclose(mean, mean_sk, rtol=0, atol=1e-8)
    cov_sk = cov_sk if outputs == 1 else cov_sk[..., 0]  # scikit-learn repeats it per output
    np.testing.assert_allclose(cov, cov_sk, rtol=0, atol=1e-8)
    _, std = gpr.predict(Xs, return_std=True)
    np.testing.assert_allclose(std, np.sqrt(np.clip(np.diag(cov_sk), 0, None)), rtol=0, atol=1e-8)
    assert gpr.log_marginal_likelihood_value_ == pytest.approx(sk.log_marginal_likelihood_value_, abs=1e-8)


FAMILIES = [
    (lambda: Constant(1.0) * RBF(1.0), lambda: skk.ConstantKernel(1.0) * skk.RBF(1.0)),
    (lambda: Constant(1.0) * Periodic(1.0, 2.0), lambda: skk.ConstantKernel(1.0) * skk.ExpSineSquared(1.0, 2.0)),
]


@pytest.mark.parametrize("ours, peer", FAMILIES, ids=["rbf", "periodic"])
def test_fitted_likelihood_at_least_scikit_learn(ours, peer) -> None:
    X, Y = make_data(n=40, outputs=2, seed=1)
    gpr = GPR(ours(), noise=1.0, n_restarts=2, random_state=0).fit(X, Y)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scikit-learn's bound warnings
        sk = GaussianProcessRegressor(
            peer() + skk.WhiteKernel(1.0, (1e-10, 1e5)), alpha=gpr.jitter, n_restarts_optimizer=2, random_state=0
        ).fit(X, Y)
    lml, lml_sk = gpr.log_marginal_likelihood_value_, sk.log_marginal_likelihood_value_
    assert lml >= lml_sk - 1e-7 * abs(lml_sk)
    # our value is the likelihood of the hyperparameters we report (recomputed independently)
    assert gpr.log_marginal_likelihood(gpr.theta_) == pytest.approx(lml, abs=1e-9)


def test_named_kernel_fits_as_well() -> None:
    X, Y = make_data(n=60, outputs=2, seed=1)
    gpr = oc.models.GPR(kernel="rbf").fit(X, Y)
    sk = GaussianProcessRegressor(
        skk.ConstantKernel(1.0) * skk.RBF(1.0) + skk.WhiteKernel(1.0, (1e-10, 1e5)), alpha=1e-10, random_state=0
    ).fit(X, Y)
    assert gpr.log_marginal_likelihood_value_ >= sk.log_marginal_likelihood_value_ - 1e-6
    mean, cov = gpr.predict(Xs, return_cov=True)
    assert mean.shape == (25, 2) and cov.shape == (25, 25)


def test_likelihood_gradient_matches_finite_differences() -> None:
    X, Y = make_data(n=30, outputs=2)
    gpr = GPR(Constant(1.0) * RBF([0.8]) * Periodic(1.0, 2.5), noise=0.05, optimize=False).fit(X, Y)
    theta = gpr.theta_ + np.array([0.1, -0.2, 0.3, 0.1, 0.2])  # away from any optimum
    _, grad = gpr.log_marginal_likelihood(theta, eval_gradient=True)
    h = 1e-6
    fd = np.array([
        (gpr.log_marginal_likelihood(theta + h * e) - gpr.log_marginal_likelihood(theta - h * e)) / (2 * h)
        for e in np.eye(theta.size)
    ])
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-6)


def test_outputs_share_hyperparameters_and_are_independent() -> None:
    X, Y = make_data(outputs=2)
    kernel = Constant(1.3) * RBF(0.7)
    both = GPR(kernel, noise=0.02, optimize=False).fit(X, Y)
    ones = [GPR(kernel, noise=0.02, optimize=False).fit(X, Y[:, o]) for o in range(2)]
    np.testing.assert_allclose(both.predict(Xs), np.stack([g.predict(Xs) for g in ones], axis=1), atol=1e-12)
    assert both.log_marginal_likelihood_value_ == pytest.approx(sum(g.log_marginal_likelihood_value_ for g in ones))


def _check_moments(samples: np.ndarray, mean: np.ndarray, cov: np.ndarray) -> None:
    """Empirical mean and covariance within 5 standard errors of the exact ones."""
    n = samples.shape[0]
    var = np.diag(cov)
    np.testing.assert_array_less(np.abs(samples.mean(0) - mean), 5 * np.sqrt(var / n) + 1e-12)
    emp = np.cov(samples, rowvar=False)
    se = np.sqrt((np.outer(var, var) + cov**2) / n)  # std of a sample covariance (Gaussian)
    np.testing.assert_array_less(np.abs(emp - cov), 5 * se + 1e-12)


def test_prior_and_posterior_samples_have_the_right_moments() -> None:
    X, Y = make_data(outputs=2)
    gpr = GPR(Constant(1.3) * RBF(0.7), noise=0.02, optimize=False)
    pts = np.array([[-0.5], [0.3], [1.0], [2.2], [5.5]])
    prior = gpr.sample_prior(pts, n=4000, random_state=0)
    assert prior.shape == (4000, 5)
    _check_moments(prior, np.zeros(5), gpr.kernel(pts))
    gpr.fit(X, Y)
    post = gpr.sample_posterior(pts, n=4000, random_state=1)
    assert post.shape == (4000, 5, 2)
    mean, cov = gpr.predict(pts, return_cov=True)
    for o in range(2):
        _check_moments(post[..., o], mean[:, o], cov)
    # the bounds are meaningful: a wrong covariance (scaled by 1.3) fails them
    with pytest.raises(AssertionError):
        _check_moments(post[..., 0], mean[:, 0], 1.3 * cov)


def test_samples_on_a_dense_grid_have_the_predictive_moments() -> None:
    """300 grid points, 1e-6 noise: the predictive covariance is numerically singular. Its
    mean and covariance equal scikit-learn's, and prior and posterior samples (drawn
    through the jittered Cholesky factor) have those moments (5 standard errors)."""
    X, Y = make_data(outputs=2)
    gpr = GPR(Constant(1.0) * RBF(1.0), noise=1e-6, noise_bounds="fixed", optimize=False).fit(X, Y)
    grid = np.linspace(0, 5, 300)
    kernel = skk.ConstantKernel(1.0, "fixed") * skk.RBF(1.0, "fixed")
    sk = GaussianProcessRegressor(kernel, alpha=1e-6 + gpr.jitter, optimizer=None).fit(X, Y)
    m_sk, c_sk = sk.predict(grid[:, None], return_cov=True)
    m, c = gpr.predict(grid, return_cov=True)
    np.testing.assert_allclose(m, m_sk, atol=1e-7)
    np.testing.assert_allclose(c, c_sk[..., 0] if c_sk.ndim == 3 else c_sk, atol=1e-9)
    idx = np.arange(0, 300, 15)  # 20 points for the moment checks
    post = gpr.sample_posterior(grid, n=4000, random_state=0)
    assert post.shape == (4000, 300, 2)
    for o in range(2):
        _check_moments(post[:, idx, o], m[idx, o], c[np.ix_(idx, idx)])
    prior = gpr.sample_prior(grid, n=4000, random_state=1)
    _check_moments(prior[:, idx, 0], np.zeros(idx.size), gpr.kernel_(grid[idx, None]))


def test_reference_holds_mean_and_inverse_variance() -> None:
    X, Y = make_data(outputs=2)
    gpr = GPR(Constant(1.3) * RBF(0.7), noise=0.02, optimize=False).fit(X, Y)
    ref = gpr.reference(Xs, reg=0.0, dt=0.1)
    mean, std = gpr.predict(Xs, return_std=True)
    assert isinstance(ref, oc.Reference) and ref.mu.shape == (25, 2) and ref.Q.shape == (25, 2, 2)
    np.testing.assert_allclose(ref.mu, mean)
    np.testing.assert_allclose(ref.Q, np.eye(2) / std[:, None, None] ** 2, rtol=1e-8)


def test_save_load_round_trip(tmp_path) -> None:
    X, Y = make_data(outputs=2)
    gpr = GPR("periodic", n_restarts=1, random_state=0).fit(X, Y)
    gpr.save(tmp_path / "gpr.npz")
    back = GPR.load(tmp_path / "gpr.npz")
    m0, c0 = gpr.predict(Xs, return_cov=True)
    m1, c1 = back.predict(Xs, return_cov=True)
    np.testing.assert_allclose(m1, m0, atol=1e-12)
    np.testing.assert_allclose(c1, c0, atol=1e-12)
    assert back.log_marginal_likelihood_value_ == pytest.approx(gpr.log_marginal_likelihood_value_)
    assert "Periodic" in repr(back)


def test_bad_input_and_caller_arrays() -> None:
    X, Y = make_data(outputs=2)
    X0, Y0, Xs0 = X.copy(), Y.copy(), Xs.copy()
    gpr = GPR("rbf").fit(X, Y)
    gpr.predict(Xs, return_cov=True)
    gpr.sample_posterior(Xs, n=2, random_state=0)
    gpr.reference(Xs)
    np.testing.assert_array_equal(X, X0)
    np.testing.assert_array_equal(Y, Y0)
    np.testing.assert_array_equal(Xs, Xs0)
    Xn = X.copy()
    Xn[7, 0] = np.nan
    with pytest.raises(InputError, match="sample 7"):
        GPR().fit(Xn, Y)
    Yn = Y.copy()
    Yn[3, 1] = np.inf
    with pytest.raises(InputError, match="Y.*sample 3"):
        GPR().fit(X, Yn)
    with pytest.raises(InputError, match="Xs"):
        gpr.predict(np.array([[np.nan]]))
    with pytest.raises(InputError, match="input dimensions"):
        gpr.predict(np.zeros((3, 2)))
    with pytest.raises(InputError, match="Y"):
        GPR().fit(X, Y[:-1])
    with pytest.raises(InputError, match="kernel"):
        GPR(kernel="matern")
    with pytest.raises(InputError, match="noise"):
        GPR(noise=-1.0)
    with pytest.raises(NotFittedError):
        GPR().predict(Xs)


def test_noise_and_jitter_are_named_errors():
    # issue 15 (catalogue): noise="abc" gave a ufunc TypeError, an array an ambiguous truth value
    for kw in (dict(noise="abc"), dict(noise=np.array([1.0, 2.0])), dict(noise=1 + 1j), dict(jitter="abc")):
        with pytest.raises(InputError, match=next(iter(kw))):
            GPR(**kw)
