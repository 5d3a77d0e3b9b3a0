"""Kernels: values against scikit-learn, analytic gradients against finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.gaussian_process import kernels as skk

from occtrl.exceptions import InputError
from occtrl.models.kernels import RBF, Constant, Kernel, Periodic, Product, Sum, White, kernel_from_spec

rng = np.random.default_rng(3)
X = rng.normal(size=(9, 2))
Y = rng.normal(size=(5, 2))

PAIRS = [
    (RBF(0.8), skk.RBF(0.8)),
    (RBF([0.5, 2.0]), skk.RBF([0.5, 2.0])),
    (Periodic(0.7, 1.3), skk.ExpSineSquared(0.7, 1.3)),
    (White(0.3), skk.WhiteKernel(0.3)),
    (Constant(2.5), skk.ConstantKernel(2.5)),
    (Constant(2.0) * RBF([0.5, 2.0]) + White(0.1), skk.ConstantKernel(2.0) * skk.RBF([0.5, 2.0]) + skk.WhiteKernel(0.1)),
    (1.5 * Periodic(0.7, 1.3) * RBF(2.0), 1.5 * skk.ExpSineSquared(0.7, 1.3) * skk.RBF(2.0)),
    (2.0 * RBF(0.3, "fixed") + White(0.2) + 0.5, 2.0 * skk.RBF(0.3, "fixed") + skk.WhiteKernel(0.2) + 0.5),
]
IDS = [repr(k) for k, _ in PAIRS]


@pytest.mark.parametrize("ours, peer", PAIRS, ids=IDS)
def test_values_match_scikit_learn(ours: Kernel, peer) -> None:
    np.testing.assert_allclose(ours(X), peer(X), rtol=0, atol=1e-14)
    np.testing.assert_allclose(ours(X, Y), peer(X, Y), rtol=0, atol=1e-14)
    np.testing.assert_allclose(ours.diag(X), peer.diag(X), rtol=0, atol=1e-14)
    np.testing.assert_allclose(ours.theta, peer.theta, rtol=0, atol=1e-14)
    np.testing.assert_allclose(ours.bounds, peer.bounds, rtol=0, atol=1e-12)


@pytest.mark.parametrize("ours, peer", PAIRS, ids=IDS)
def test_gradient_matches_finite_differences(ours: Kernel, peer) -> None:
    K, dK = ours(X, eval_gradient=True)
    theta = ours.theta
    assert dK.shape == (theta.size,) + K.shape
    h = 1e-6
    for j in range(theta.size):
        e = np.zeros_like(theta)
        e[j] = h
        fd = (ours.clone_with_theta(theta + e)(X) - ours.clone_with_theta(theta - e)(X)) / (2 * h)
        np.testing.assert_allclose(dK[j], fd, rtol=1e-6, atol=1e-8, err_msg=ours.theta_names[j])


def test_fixed_hyperparameters_are_not_in_theta() -> None:
    k = Constant(2.0, "fixed") * RBF(0.5)
    assert k.n_dims == 1 and k.theta_names == ["k2__length_scale"]
    np.testing.assert_allclose(k.theta, [np.log(0.5)])
    k2 = k.clone_with_theta([np.log(0.25)])
    assert k2.k1.value == 2.0 and k2.k2.length_scale == pytest.approx(0.25)
    assert k.k2.length_scale == 0.5  # the original is untouched


def test_algebra_and_spec_round_trip() -> None:
    k = 2.0 * RBF([0.5, 2.0]) + White(0.1, "fixed") * 1.0
    assert isinstance(k, Sum) and isinstance(k.k1, Product) and isinstance(k.k1.k1, Constant)
    k2 = kernel_from_spec(k.to_json())
    np.testing.assert_array_equal(k2(X), k(X))
    np.testing.assert_array_equal(k2.theta, k.theta)
    np.testing.assert_array_equal(k2.bounds, k.bounds)


def test_bad_hyperparameters_raise() -> None:
    with pytest.raises(InputError, match="length_scale"):
        RBF(-1.0)
    with pytest.raises(InputError, match="period"):
        Periodic(1.0, 0.0)
    with pytest.raises(InputError, match="bounds"):
        RBF(1.0, (2.0, 1.0))
    with pytest.raises(InputError, match="length scales"):
        RBF([1.0, 2.0, 3.0])(X)
    with pytest.raises(InputError, match="combine"):
        RBF(1.0) + "a"
    with pytest.raises(InputError, match="theta"):
        RBF(1.0).clone_with_theta([0.0, 1.0])


def test_bad_length_scales_and_inputs_are_named():
    # issue 15 (catalogue): length_scale="abc" a raw float() error, NaN inputs a NaN Gram matrix
    for ls in ("abc", {"a": 1}, 1 + 1j, -1.0):
        with pytest.raises(InputError, match="length_scale"):
            RBF(ls)
    for X in (np.array([[0.0], [np.nan]]), "abc", [[1.0, 2.0], [3.0]]):
        with pytest.raises(InputError, match="X"):
            RBF(0.3)(X)
