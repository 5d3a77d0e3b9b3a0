"""Basis functions (eq. 7-8, Bernstein, Fourier, von Mises): values, derivatives, errors."""

import numpy as np
import pytest
from scipy.special import comb

from occtrl.exceptions import InputError
from occtrl.models.basis import (
    BernsteinBasis,
    FourierBasis,
    PeriodicRadialBasis,
    RadialBasis,
    widths_from_overlap,
)

x = np.linspace(-0.2, 1.2, 57)


def test_rbf_equals_eq7_and_rescaled_eq8():
    b = RadialBasis.cover(5, 0, 1, overlap=0.5)
    c = np.linspace(0, 1, 5)
    sigma = 0.25 / np.sqrt(2 * np.log(2))
    ref = np.exp(-0.5 * (x[:, None] - c[None]) ** 2 / sigma**2)
    np.testing.assert_allclose(b(x), ref, rtol=1e-13)
    # neighbour overlap
    assert b(np.array([0.25]))[0, 2] == pytest.approx(0.5)
    bn = RadialBasis.cover(5, 0, 1, overlap=0.5, normalized=True)
    np.testing.assert_allclose(bn(x), ref / ref.sum(1, keepdims=True), rtol=1e-12)


def test_rescaled_rbf_finite_far_from_centres():
    bn = RadialBasis.cover(4, 0, 1, width=0.01, normalized=True)
    phi = bn(np.array([50.0, -50.0]))
    assert np.isfinite(phi).all()
    np.testing.assert_allclose(phi.sum(1), 1.0)
    np.testing.assert_allclose(phi[0], [0, 0, 0, 1], atol=1e-12)


def test_multivariate_rbf_eq7_full_form():
    rng = np.random.default_rng(0)
    c = rng.uniform(size=(6, 2))
    w = rng.uniform(0.1, 0.3, size=(6, 2))
    X = rng.uniform(size=(20, 2))
    b = RadialBasis(c, w)
    ref = np.array([[np.exp(-0.5 * (xi - ck) @ np.diag(1 / wk**2) @ (xi - ck)) for ck, wk in zip(c, w)] for xi in X])
    np.testing.assert_allclose(b(X), ref, rtol=1e-12)
    g = RadialBasis.grid([3, 4], [0, 0], [1, 2])
    assert g.n_basis == 12 and g(X).shape == (20, 12)


@pytest.mark.parametrize(
    "basis",
    [
        RadialBasis.cover(6, 0, 1),
        RadialBasis.cover(6, 0, 1, normalized=True),
        PeriodicRadialBasis.cover(7),
        BernsteinBasis(5, 0, 1),
        FourierBasis.cover(5, 0, 1),
    ],
)
def test_derivative_against_finite_differences(basis):
    h = 1e-6
    d_num = (basis(x + h) - basis(x - h)) / (2 * h)
    np.testing.assert_allclose(basis.derivative(x), d_num, atol=1e-6 * max(1, np.abs(d_num).max()))


def test_bernstein_closed_form_and_partition_of_unity():
    b = BernsteinBasis(5, 0, 2)
    u = x / 2
    ref = np.column_stack([comb(4, k) * u**k * (1 - u) ** (4 - k) for k in range(5)])
    np.testing.assert_allclose(b(x), ref, atol=1e-13)
    np.testing.assert_allclose(b(x).sum(1), 1.0)


def test_fourier_columns_and_period():
    f = FourierBasis(5, period=2.0)
    w = np.pi
    np.testing.assert_allclose(f(x), np.column_stack([np.ones_like(x), np.cos(w * x), np.sin(w * x), np.cos(2 * w * x), np.sin(2 * w * x)]), atol=1e-13)
    np.testing.assert_allclose(f(x + 2.0), f(x), atol=1e-12)


def test_von_mises_periodic_and_normalized():
    b = PeriodicRadialBasis.cover(8)
    th = np.linspace(0, 2 * np.pi, 40)
    np.testing.assert_allclose(b(th + 2 * np.pi), b(th), atol=1e-12)
    np.testing.assert_allclose(b(th).sum(1), 1.0)


def test_widths_from_overlap():
    c = np.array([0.0, 1.0, 3.0])
    w = widths_from_overlap(c, 0.5)
    np.testing.assert_allclose(np.exp(-0.5 * np.array([1.0, 2.0, 2.0]) ** 2 / w**2), 0.5)


def test_bad_input():
    with pytest.raises(InputError, match="width"):
        RadialBasis([0.0, 1.0], 0.0)
    with pytest.raises(InputError, match="basis function 1"):
        RadialBasis([0.0, 1.0], [0.1, 0.0])
    with pytest.raises(InputError):
        RadialBasis.cover(5, 0, 1, width=0.0)
    with pytest.raises(InputError):
        PeriodicRadialBasis([0.0, 1.0], 0.0)
    with pytest.raises(InputError):
        RadialBasis.cover(5, 1, 1)
    with pytest.raises(InputError, match="overlap"):
        RadialBasis.cover(5, 0, 1, overlap=1.0)
    with pytest.raises(InputError, match="non-finite"):
        RadialBasis.cover(5)(np.array([0.1, np.nan]))
    with pytest.raises(InputError):
        BernsteinBasis(0)


def test_cover_range_must_be_numbers():
    # issue 15 (catalogue): low=None / "abc" gave a ufunc TypeError, an array an ambiguous truth value
    from occtrl.models import RadialBasis

    for kw in (dict(low=None), dict(low="abc"), dict(high=np.array([1.0, 2.0])), dict(high=1 + 1j)):
        with pytest.raises(InputError, match="cover: (low|high)"):
            RadialBasis.cover(5, **{"low": 0.0, "high": 1.0, **kw})
