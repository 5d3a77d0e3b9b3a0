"""Tests of occtrl.models.trajectory_gaussian (section 3.6, eq. 25-26)."""

import numpy as np
import pytest

from occtrl.exceptions import InputError
from occtrl.models import Reference, TrajectoryGaussian


def _demos(M=6, T=30, seed=0):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, T)
    out = []
    for _ in range(M):
        a, b, c = rng.normal(size=3) * [0.3, 0.2, 0.1]
        out.append(np.column_stack([np.sin(np.pi * t) * (1 + a) + b * t, t + c * np.sin(2 * np.pi * t)]))
    return np.stack(out)


def test_fit_moments_and_eigen_regularization():
    X = _demos()
    X0 = X.copy()
    floor = 1e-4
    tg = TrajectoryGaussian(min_eigenvalue=floor).fit(X)
    np.testing.assert_array_equal(X, X0)
    np.testing.assert_allclose(tg.mean_, X.mean(0), rtol=1e-12)
    Xi = X.reshape(len(X), -1)
    S = np.cov(Xi.T)
    w, V = np.linalg.eigh(S)
    # eq. 25: eigenvalues max(lambda, floor) with the same eigenvectors
    expected = (V * np.maximum(w, floor)) @ V.T
    np.testing.assert_allclose(tg.covariance_, expected, atol=1e-10)
    assert tg.eigenvalues_.min() >= floor * (1 - 1e-9)
    # keep only 2 eigencomponents: the rest at the floor
    t2 = TrajectoryGaussian(min_eigenvalue=floor, n_eig=2).fit(X)
    assert np.sum(t2.eigenvalues_ > 1.01 * floor) == 2
    np.testing.assert_allclose(t2.eigenvalues_[:2], np.sort(w)[::-1][:2], rtol=1e-9)


def test_sampling_eq26_statistics_and_reproducible():
    tg = TrajectoryGaussian(min_eigenvalue=1e-6, random_state=0).fit(_demos())
    Y = tg.sample(20000)
    assert Y.shape == (20000, 30, 2)
    np.testing.assert_allclose(Y.mean(0), tg.mean_, atol=0.01)
    Yi = Y.reshape(len(Y), -1)
    v = tg.eigenvectors_[:, 0]
    np.testing.assert_allclose(np.var(Yi @ v), tg.eigenvalues_[0], rtol=0.05)
    np.testing.assert_array_equal(tg.sample(3, random_state=1), tg.sample(3, random_state=1))


def test_condition_on_via_points_matches_closed_form():
    tg = TrajectoryGaussian(min_eigenvalue=1e-3).fit(_demos())
    start, goal = np.array([0.1, -0.05]), np.array([0.2, 1.1])
    c = tg.condition({0: start, -1: goal})
    np.testing.assert_allclose(c.mean_[0], start)
    np.testing.assert_allclose(c.mean_[-1], goal)
    n = 60
    i = np.r_[0, 1, n - 2, n - 1]
    o = np.setdiff1d(np.arange(n), i)
    S, mu = tg.covariance_, tg.mean_.reshape(-1)
    G = S[np.ix_(o, i)] @ np.linalg.inv(S[np.ix_(i, i)])
    np.testing.assert_allclose(c.mean_.reshape(-1)[o], mu[o] + G @ (np.r_[start, goal] - mu[i]), rtol=1e-9)
    np.testing.assert_allclose(c.covariance_[np.ix_(o, o)], S[np.ix_(o, o)] - G @ S[np.ix_(i, o)], atol=1e-10)
    # conditioned samples pass (nearly) through the points
    samples = c.sample(200, random_state=0)
    assert np.abs(samples[:, 0] - start).max() < 0.2
    # only one dimension at a middle step
    c1 = tg.condition({15: [0.5]}, dims=[1])
    assert c1.mean_[15, 1] == 0.5
    with pytest.raises(InputError, match="outside"):
        tg.condition({40: start})
    with pytest.raises(InputError, match="shape"):
        tg.condition({3: [1.0, 2.0, 3.0]})


def test_reference_and_persistence(tmp_path):
    tg = TrajectoryGaussian(min_eigenvalue=1e-4).fit(_demos())
    ref = tg.reference(dt=0.01)
    assert isinstance(ref, Reference) and ref.mu.shape == (30, 2)
    blocks = tg.step_covariances()
    np.testing.assert_allclose(ref.Q[7], np.linalg.inv(blocks[7] + 1e-6 * np.eye(2)), rtol=1e-8)
    tg.save(tmp_path / "t.npz")
    back = TrajectoryGaussian.load(tmp_path / "t.npz")
    np.testing.assert_array_equal(back.covariance_, tg.covariance_)
    assert "60-D" in repr(back)


def test_bad_input():
    X = list(_demos())
    X[3] = X[3][:20]
    with pytest.raises(InputError, match="demo 3 has 20 steps"):
        TrajectoryGaussian().fit(X)
    with pytest.raises(InputError, match="min_eigenvalue"):
        TrajectoryGaussian(min_eigenvalue=0.0)


def test_settings_and_via_points_are_checked():
    # issue 15 (catalogue): min_eigenvalue=None a ufunc TypeError; a NaN via-point returned a
    # NaN trajectory distribution silently
    with pytest.raises(InputError, match="min_eigenvalue"):
        TrajectoryGaussian(min_eigenvalue=None)
    t = np.linspace(0, 1, 20)
    model = TrajectoryGaussian().fit([np.column_stack([t + 0.05 * m, t**2]) for m in range(3)])
    for value in (np.array([np.nan, 0.0]), np.array([np.inf, 0.0]), np.array([1e160, 0.0])):
        with pytest.raises(InputError, match="via-point"):
            model.condition({5: value})
