"""Tests of occtrl.models.init (k-means++ and k-bins) and occtrl.models.sequences."""

import numpy as np
import pytest

from occtrl.exceptions import DegenerateDataWarning, InputError
from occtrl.models.init import kbins, kbins_labels, kmeans_plus_plus
from occtrl.models.sequences import as_sequences


def test_kmeans_plus_plus_one_center_per_separated_cluster():
    rng = np.random.default_rng(0)
    centers = np.array([[0.0, 0.0], [100.0, 0.0], [0.0, 100.0], [100.0, 100.0]])
    X = np.vstack([c + rng.normal(size=(50, 2)) for c in centers])
    C = kmeans_plus_plus(X, 4, np.random.default_rng(3))
    assert C.shape == (4, 2)
    # every center is a sample and each true cluster gets exactly one
    assert all((np.abs(X - c).sum(1) == 0).any() for c in C)
    nearest = np.argmin(((C[:, None] - centers[None]) ** 2).sum(-1), axis=1)
    assert sorted(nearest.tolist()) == [0, 1, 2, 3]


def test_kmeans_plus_plus_reproducible_and_degenerate():
    X = np.random.default_rng(1).normal(size=(30, 3))
    np.testing.assert_array_equal(kmeans_plus_plus(X, 5, 7), kmeans_plus_plus(X, 5, 7))
    Xd = np.repeat(np.array([[1.0, 2.0], [3.0, 4.0]]), 10, axis=0)
    with pytest.warns(DegenerateDataWarning):
        C = kmeans_plus_plus(Xd, 4, 0)
    assert np.isfinite(C).all() and C.shape == (4, 2)


def test_kbins_matches_manual_segments():
    rng = np.random.default_rng(2)
    seqs = [rng.normal(size=(12, 2)), rng.normal(size=(9, 2))]
    K = 3
    means, covs, priors = kbins(seqs, K, return_params=True, reg=0.5)
    # segment bounds: round(linspace(0, T, K+1)) -> 12: [0,4,8,12], 9: [0,3,6,9]
    pools = [np.vstack([seqs[0][4 * k : 4 * k + 4], seqs[1][3 * k : 3 * k + 3]]) for k in range(K)]
    np.testing.assert_allclose(means, [p.mean(0) for p in pools], rtol=1e-14)
    np.testing.assert_allclose(covs, [np.cov(p.T, bias=True) + 0.5 * np.eye(2) for p in pools], rtol=1e-12)
    np.testing.assert_allclose(priors, [7 / 21] * 3)
    np.testing.assert_array_equal(kbins(seqs, K), means)
    lab = kbins_labels([12, 9], K)
    assert lab.tolist() == [0] * 4 + [1] * 4 + [2] * 4 + [0] * 3 + [1] * 3 + [2] * 3


def test_kbins_bad_input():
    with pytest.raises(InputError, match="sequence 1"):
        kbins([np.zeros((10, 2)), np.zeros((2, 2))], 3)
    bad = np.zeros((10, 2))
    bad[4, 1] = np.nan
    with pytest.raises(InputError, match="sequence 1.*sample 4, dimension 1"):
        kbins([np.zeros((10, 2)), bad], 3)


def test_as_sequences_forms_and_copies():
    X = np.arange(20.0).reshape(10, 2)
    X0 = X.copy()
    seqs = as_sequences(X, lengths=[4, 6])
    assert [s.shape for s in seqs] == [(4, 2), (6, 2)]
    seqs[0][:] = -1
    np.testing.assert_array_equal(X, X0)
    with pytest.raises(InputError, match="lengths sum"):
        as_sequences(X, lengths=[4, 5])
    with pytest.raises(InputError, match="sequence 1: has D=3"):
        as_sequences([np.zeros((3, 2)), np.zeros((3, 3))])


def test_kbins_scale_and_sizes():
    rng = np.random.default_rng(2)
    seqs = [rng.normal(size=(40, 2)).cumsum(0) for _ in range(2)]
    m, c, p = kbins(seqs, 4, return_params=True)
    mb, cb, pb = kbins([s + 1e12 for s in seqs], 4, return_params=True)  # centered covariances: no cancellation
    np.testing.assert_allclose(cb, c, rtol=1e-3, atol=1e-6)
    np.testing.assert_allclose(mb - 1e12, m, atol=1e-3)
    with pytest.raises(InputError, match="spread over .* rescale"):
        kbins([1e160 * s for s in seqs], 4, return_params=True)
    for K in (2.5, None, 0):
        with pytest.raises(InputError, match="K must be an integer >= 1"):
            kbins(seqs, K)
        with pytest.raises(InputError, match="K must be an integer >= 1"):
            kmeans_plus_plus(seqs[0], K)
    with pytest.raises(InputError, match="non-finite"):
        kmeans_plus_plus(np.array([[0.0], [np.nan]]), 1)
