"""Tests of occtrl.models.gaussian against scipy and closed forms."""

import warnings

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from occtrl.exceptions import DegenerateDataWarning, InputError
from occtrl.models.gaussian import (
    check_covariance_type,
    condition_gaussian,
    estimate_covariances,
    gaussian_product,
    log_gaussian,
    logsumexp,
    precision_cholesky,
    to_full,
)

rng = np.random.default_rng(0)
K, D, N = 3, 4, 50


def _spd(k, d, r=rng):
    A = r.normal(size=(k, d, d))
    return A @ np.swapaxes(A, 1, 2) + 0.5 * np.eye(d)


def _native(ct):
    full = _spd(K, D)
    return {
        "full": full,
        "diag": rng.uniform(0.5, 2.0, size=(K, D)),
        "spherical": rng.uniform(0.5, 2.0, size=K),
        "tied": full[0],
    }[ct]


@pytest.mark.parametrize("ct", ["full", "diag", "spherical", "tied"])
def test_log_gaussian_matches_scipy(ct):
    X = rng.normal(size=(N, D))
    means = rng.normal(size=(K, D))
    cov = _native(ct)
    lp = log_gaussian(X, means, precision_cholesky(cov, ct), ct)
    full = to_full(cov, ct, K, D)
    ref = np.stack([multivariate_normal(means[k], full[k]).logpdf(X) for k in range(K)], axis=1)
    np.testing.assert_allclose(lp, ref, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("ct", ["full", "diag", "spherical", "tied"])
def test_estimate_covariances_weighted(ct):
    X = rng.normal(size=(N, D))
    resp = rng.uniform(size=(N, K))
    resp /= resp.sum(1, keepdims=True)
    nk = resp.sum(0)
    means = resp.T @ X / nk[:, None]
    cov = estimate_covariances(X, resp, nk, means, ct, 0.1)
    full = np.stack([np.cov(X.T, aweights=resp[:, k], bias=True) for k in range(K)])
    if ct == "full":
        ref = full + 0.1 * np.eye(D)
    elif ct == "diag":
        ref = np.diagonal(full, axis1=1, axis2=2) + 0.1
    elif ct == "spherical":
        ref = np.diagonal(full, axis1=1, axis2=2).mean(1) + 0.1
    else:
        ref = (nk[:, None, None] * full).sum(0) / nk.sum() + 0.1 * np.eye(D)
    np.testing.assert_allclose(cov, ref, rtol=1e-10, atol=1e-12)


def test_precision_cholesky_singular_warns_and_stays_finite():
    cov = np.zeros((2, 3, 3))
    cov[0] = np.eye(3)
    cov[1] = np.outer([1.0, 2.0, 3.0], [1.0, 2.0, 3.0])  # rank one
    with pytest.warns(DegenerateDataWarning):
        U = precision_cholesky(cov, "full")
    assert np.isfinite(U).all()
    np.testing.assert_allclose(U[0] @ U[0].T, np.eye(3))
    with pytest.warns(DegenerateDataWarning):
        assert np.isfinite(precision_cholesky(np.array([0.0, 1.0]), "spherical")).all()


def test_logsumexp_no_nan():
    a = np.array([[-np.inf, -np.inf], [1000.0, 1000.0], [-1000.0, 0.0]])
    out = logsumexp(a, axis=1)
    assert out[0] == -np.inf
    np.testing.assert_allclose(out[1:], [1000.0 + np.log(2), np.log1p(np.exp(-1000.0))])


def test_condition_gaussian_closed_form_shared_and_per_query():
    mean = rng.normal(size=(K, D))
    cov = _spd(K, D)
    i, o = np.array([0, 2]), np.array([3, 1])
    x = rng.normal(size=(5, 2))
    mu, sigma, log_h = condition_gaussian(mean, cov, x, i, o)
    for k in range(K):
        Sii = cov[k][np.ix_(i, i)]
        Soi = cov[k][np.ix_(o, i)]
        G = Soi @ np.linalg.inv(Sii)
        np.testing.assert_allclose(mu[:, k], mean[k, o] + (x - mean[k, i]) @ G.T, rtol=1e-12)
        np.testing.assert_allclose(sigma[k], cov[k][np.ix_(o, o)] - G @ Soi.T, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(log_h[:, k], multivariate_normal(mean[k, i], Sii).logpdf(x), rtol=1e-12)
    # per-query components (here all equal) give the same answer
    mu2, sigma2, log_h2 = condition_gaussian(
        np.broadcast_to(mean, (5, K, D)), np.broadcast_to(cov, (5, K, D, D)), x, i, o
    )
    np.testing.assert_allclose(mu2, mu, rtol=1e-13)
    np.testing.assert_allclose(sigma2, np.broadcast_to(sigma, (5, K, 2, 2)), rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(log_h2, log_h, rtol=1e-13)


def test_gaussian_product_closed_form():
    P = 3
    means = rng.normal(size=(P, D))
    covs = _spd(P, D)
    Q = np.linalg.inv(covs)
    mean, cov, prec = gaussian_product(means, Q)
    cov_ref = np.linalg.inv(Q.sum(0))
    np.testing.assert_allclose(cov, cov_ref, rtol=1e-10)
    np.testing.assert_allclose(mean, cov_ref @ np.einsum("pij,pj->i", Q, means), rtol=1e-10)
    np.testing.assert_allclose(prec, Q.sum(0), rtol=1e-12)
    # the product density is proportional to the product of the factor densities
    xs = rng.normal(size=(4, D))
    lp = sum(multivariate_normal(means[p], covs[p]).logpdf(xs) for p in range(P))
    lq = multivariate_normal(mean, cov).logpdf(xs)
    np.testing.assert_allclose(np.diff(lp - lq), 0.0, atol=1e-9)


def test_check_covariance_type():
    with pytest.raises(InputError, match="covariance_type"):
        check_covariance_type("fulll")


def test_repair_floors_only_the_failing_components_at_the_stated_floor():
    from occtrl.models.gaussian import covariance_factors, max_last, repair_covariances

    good = _spd(2, 3)
    bad = np.outer([1.0, 2.0, 3.0], [1.0, 2.0, 3.0])  # rank one: eigenvalues 14, 0, 0
    cov = np.stack([good[0], bad, good[1]])
    assert repair_covariances(good, "full") is good  # nothing to repair: the input itself
    with pytest.warns(DegenerateDataWarning, match="component 1"):
        fixed = repair_covariances(cov, "full", floor=1e-3)
    np.testing.assert_array_equal(fixed[[0, 2]], cov[[0, 2]])
    w = np.linalg.eigvalsh(fixed[1])
    np.testing.assert_allclose(np.sort(w), [1e-3, 1e-3, 14.0], rtol=1e-9)  # floored, top kept
    with pytest.warns(DegenerateDataWarning):
        c2, U = covariance_factors(cov, "full", floor=1e-3)
    np.testing.assert_allclose(c2, fixed, rtol=1e-12)
    np.testing.assert_allclose(U @ np.swapaxes(U, 1, 2), np.linalg.inv(fixed), rtol=1e-8)
    assert np.all(np.tril(U, -1) == 0)
    # a positive definite matrix whose smallest eigenvalue is below the floor is floored too
    small = np.diag([1.0, 1e-9, 2.0])[None]
    with pytest.warns(DegenerateDataWarning):
        np.testing.assert_allclose(np.linalg.eigvalsh(repair_covariances(small, "full", 1e-6)[0]), [1e-6, 1.0, 2.0])
    with pytest.warns(DegenerateDataWarning, match="variance of component 1"):
        np.testing.assert_array_equal(repair_covariances(np.array([[1.0, 2.0], [0.0, -1.0]]), "diag", 0.5), [[1.0, 2.0], [0.5, 0.5]])
    a = rng.normal(size=(4, 5, 6))
    np.testing.assert_array_equal(max_last(a), a.max(-1))


@pytest.mark.parametrize("ct", ["full", "diag", "spherical", "tied"])
def test_log_gaussian_far_from_the_origin(ct):
    """Samples and means at 1e9: the expanded quadratic forms are taken around the mean of
    the means, so the densities equal those of the same problem moved to the origin."""
    X = rng.normal(size=(N, D))
    means = rng.normal(size=(K, D))
    cov = _native(ct)
    pc = precision_cholesky(cov, ct)
    np.testing.assert_allclose(log_gaussian(X + 1e9, means + 1e9, pc, ct), log_gaussian(X, means, pc, ct), rtol=1e-6, atol=1e-6)


def _repair_cases():
    """Per type: a well-conditioned set, one with an eigenvalue (variance) below 0.6 but
    positive definite, and one that is not positive definite."""
    full = _spd(K, D)
    low = full.copy()
    low[1] = np.diag([2.0, 0.5, 1.0, 3.0])
    singular = full.copy()
    singular[2] = np.outer(np.arange(1.0, D + 1), np.arange(1.0, D + 1))
    return {
        "full": [full, low, singular],
        "tied": [full[0], low[1], singular[2]],
        "diag": [np.full((K, D), 1.5), np.array([[1.0, 0.5, 2.0, 1.0]] * K), np.array([[1.0, 0.0, 2.0, -1.0]] * K)],
        "spherical": [np.full(K, 1.5), np.array([1.0, 0.5, 2.0]), np.array([1.0, 0.0, -2.0])],
    }


@pytest.mark.parametrize("ct", ["full", "diag", "spherical", "tied"])
@pytest.mark.parametrize("floor", [0.0, 0.6])
def test_covariance_factors_equal_repair_then_precision_cholesky(ct, floor):
    # the one-pass function against the two-step definition (a second algorithm)
    from occtrl.models.gaussian import covariance_factors, repair_covariances

    for cov in _repair_cases()[ct]:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DegenerateDataWarning)
            ref_cov = repair_covariances(cov, ct, floor)
            ref_U = precision_cholesky(ref_cov, ct)
            got_cov, got_U = covariance_factors(cov, ct, floor)
        assert got_cov.shape == cov.shape and got_U.shape == cov.shape
        np.testing.assert_allclose(got_cov, ref_cov, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(got_U, ref_U, rtol=1e-9, atol=1e-12)


def test_covariance_factors_skip_eigenvalues_when_the_bound_clears_the_floor(monkeypatch):
    # lambda_min >= 1 / ||L^-1||_F^2: a matrix whose bound clears the floor needs no eigh;
    # 1 x 1 covariance 0.5 has the bound 0.5 exactly, below a floor of 0.6: repaired to 0.6
    from occtrl.models.gaussian import covariance_factors

    cov = np.array([[[4.0, 0.0], [0.0, 5.0]]])  # ||L^-1||_F^2 = 0.45: bound 2.2 > 1
    calls = []
    real = np.linalg.eigh
    monkeypatch.setattr(np.linalg, "eigh", lambda *a, **k: calls.append(1) or real(*a, **k))
    c, U = covariance_factors(cov, "full", floor=1.0)
    assert c is cov and not calls
    with pytest.warns(DegenerateDataWarning):
        c, U = covariance_factors(np.array([[[0.5]]]), "full", floor=0.6)
    np.testing.assert_allclose(c, [[[0.6]]], rtol=1e-14)
    np.testing.assert_allclose(U, [[[1 / np.sqrt(0.6)]]], rtol=1e-14)


def test_repair_tied_asymmetric_and_relative_floor():
    from occtrl.models.gaussian import repair_covariances

    # tied: one (D, D) matrix in, one out
    bad = np.outer([1.0, 2.0], [1.0, 2.0])  # eigenvalues 5, 0
    with pytest.warns(DegenerateDataWarning, match="component 0"):
        fixed = repair_covariances(bad, "tied", floor=0.1)
    assert fixed.shape == (2, 2)
    np.testing.assert_allclose(np.linalg.eigvalsh(fixed), [0.1, 5.0], rtol=1e-12)
    # an asymmetric input is repaired as its symmetric part
    asym = np.array([[[1.0, 3.0], [1.0, 1.0]]])  # symmetric part [[1, 2], [2, 1]]: eigenvalues -1, 3
    with pytest.warns(DegenerateDataWarning):
        got = repair_covariances(asym, "full", floor=0.5)
    with pytest.warns(DegenerateDataWarning):
        ref = repair_covariances(np.array([[[1.0, 2.0], [2.0, 1.0]]]), "full", floor=0.5)
    np.testing.assert_allclose(got, ref, rtol=1e-14)
    np.testing.assert_allclose(np.linalg.eigvalsh(got[0]), [0.5, 3.0], rtol=1e-12)
    # without a floor a collapsed component gets 1e-12 x its trace
    with pytest.warns(DegenerateDataWarning):
        got = repair_covariances(np.diag([10.0, 0.0])[None], "full")
    np.testing.assert_allclose(np.linalg.eigvalsh(got[0]), [1e-11, 10.0], rtol=1e-9)
    # positive definite by Cholesky with eigenvalue 1e-14 < 1e-12 trace: left as it is
    tiny = np.diag([1.0, 1e-14])[None]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert repair_covariances(tiny, "full") is tiny
    # the warning names the first failing component
    with pytest.warns(DegenerateDataWarning, match="variance of component 1 "):
        repair_covariances(np.array([[1.0, 1.0], [0.0, 1.0], [-1.0, 1.0]]), "diag", 0.1)


def test_products_and_conditionals_are_exactly_symmetric():
    r = np.random.default_rng(3)
    # a single product (P, D) and a batch (N, M, P, D) with M != D
    Q = np.linalg.inv(_spd(3, D, r))
    means = r.normal(size=(3, D))
    _, cov, prec = gaussian_product(means, Q)
    assert np.array_equal(cov, cov.T) and np.array_equal(prec, prec.T)
    Qb = np.linalg.inv(_spd(2 * 5 * 3, D, r)).reshape(2, 5, 3, D, D)
    mb = r.normal(size=(2, 5, 3, D))
    mean_b, cov_b, prec_b = gaussian_product(mb, Qb)
    assert np.array_equal(cov_b, np.swapaxes(cov_b, -1, -2))
    for i in range(2):
        for j in range(5):
            m1, c1, _ = gaussian_product(mb[i, j], Qb[i, j])
            np.testing.assert_allclose(cov_b[i, j], c1, rtol=1e-12)
            np.testing.assert_allclose(mean_b[i, j], m1, rtol=1e-11)
    cov = _spd(K, D, r)
    x = r.normal(size=(5, 2))
    _, sigma, _ = condition_gaussian(r.normal(size=(K, D)), cov, x, np.array([0, 2]), np.array([3, 1]))
    assert np.array_equal(sigma, np.swapaxes(sigma, -1, -2))
    _, sigma_q, _ = condition_gaussian(r.normal(size=(5, K, D)), np.broadcast_to(cov, (5, K, D, D)), x, np.array([0, 2]), np.array([3, 1]))
    assert np.array_equal(sigma_q, np.swapaxes(sigma_q, -1, -2))


@pytest.mark.parametrize("ct", ["full", "diag", "spherical", "tied"])
def test_log_gaussian_far_from_the_origin_in_opposite_directions(ct):
    # the shift is the mean of the means per dimension (a scalar shift would leave 1e9 here)
    Xs = rng.normal(size=(N, D))
    means = rng.normal(size=(K, D))
    off = 1e9 * np.array([1.0, -1.0, 1.0, -1.0])
    pc = precision_cholesky(_native(ct), ct)
    np.testing.assert_allclose(log_gaussian(Xs + off, means + off, pc, ct), log_gaussian(Xs, means, pc, ct), rtol=1e-6, atol=1e-6)


def test_small_shapes_and_dtypes():
    assert logsumexp(np.zeros((1, 3)), axis=1).shape == (1,)
    np.testing.assert_allclose(logsumexp(np.zeros((1, 3)), axis=1), [np.log(3.0)])
    assert to_full(np.array([[[2]]]), "full", 1, 1).dtype == np.float64
    from occtrl.models.gaussian import covariance_factors

    cov = np.diag([2.0, 0.5])[None]  # positive definite: no floor by default, nothing repaired
    assert covariance_factors(cov, "full")[0] is cov
