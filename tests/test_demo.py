import numpy as np
import pytest

from occtrl.data import Demo, finite_difference
from occtrl.exceptions import InputError


def poly(t):
    # x(t) = 2 + 3t - t^2 + 0.5 t^3 in 2-D (second column scaled)
    x = 2 + 3 * t - t**2 + 0.5 * t**3
    dx = 3 - 2 * t + 1.5 * t**2
    ddx = -2 + 3 * t
    return np.column_stack([x, -2 * x]), np.column_stack([dx, -2 * dx]), np.column_stack([ddx, -2 * ddx])


def test_finite_difference_exact_on_quadratic_nonuniform():
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(0, 2, 40))
    y = np.column_stack([1 + 2 * t - 3 * t**2])
    np.testing.assert_allclose(finite_difference(t, y, 1), (2 - 6 * t)[:, None], atol=1e-9)


def test_derivatives_of_cubic_converge():
    t = np.linspace(0, 2, 2001)
    x, dx, ddx = poly(t)
    d = Demo(t, x)
    np.testing.assert_allclose(d.derivative(1), dx, atol=1e-5)
    np.testing.assert_allclose(d.derivative(2)[5:-5], ddx[5:-5], atol=1e-4)


def test_given_derivatives_are_used_and_features_layout():
    t = np.linspace(0, 1, 11)
    x, dx, _ = poly(t)
    d = Demo(t, x, {1: dx + 100.0})
    f = d.features(order=1, time=True)
    assert f.shape == (11, 1 + 2 + 2)
    np.testing.assert_array_equal(f[:, 0], t)
    np.testing.assert_array_equal(f[:, 3:], dx + 100.0)
    np.testing.assert_allclose(d.derivative(1, given=False), finite_difference(t, x, 1))


def test_resample_interpolates_linear_motion_exactly():
    t = np.linspace(0.0, 3.0, 31)
    x = np.column_stack([2 * t + 1, -t])
    r = Demo(t, x).resample(7)
    assert r.T == 7 and r.t[0] == 0.0 and r.t[-1] == 3.0
    np.testing.assert_allclose(r.x, np.column_stack([2 * r.t + 1, -r.t]))


def test_inputs_not_modified_and_arrays_read_only():
    t = np.linspace(0, 1, 5)
    x = np.ones((5, 2))
    t0, x0 = t.copy(), x.copy()
    d = Demo(t, x)
    d.resample(9)
    d.features(2)
    np.testing.assert_array_equal(t, t0)
    np.testing.assert_array_equal(x, x0)
    with pytest.raises(ValueError):
        d.x[0, 0] = 5.0


@pytest.mark.parametrize(
    "t, x, match",
    [
        (np.linspace(0, 1, 5), np.array([[0.0], [1], [np.nan], [2], [3]]), "demo 3: non-finite x .* sample 2"),
        (np.array([0.0, 1, 1, 2]), np.zeros((4, 1)), "not increasing at sample 2"),
        (np.linspace(0, 1, 4), np.zeros((5, 1)), "4 time stamps for 5 samples"),
        (np.array([0.0, np.inf, 2]), np.zeros((3, 1)), "non-finite t"),
    ],
)
def test_bad_demo(t, x, match):
    with pytest.raises(InputError, match=match):
        Demo(t, x, index=3)


@pytest.mark.parametrize(
    "t, y, match",
    [
        (np.array([0.0, 1, np.nan, 3]), np.arange(4.0), "non-finite t .nan. at sample 2"),
        (np.array([0.0, 1, 1, 3]), np.arange(4.0), "not increasing at sample 2"),
        (np.array([0.0, 2, 1, 3]), np.arange(4.0), "not increasing at sample 2"),
        (np.arange(4.0), np.arange(5.0), "4 time stamps for 5 samples"),
        (np.arange(4.0), np.array([0.0, np.inf, 1, 2]), "non-finite value .inf. at sample 1"),
        (np.arange(2.0), np.arange(2.0), "at least 3 samples"),
    ],
)
def test_finite_difference_rejects_bad_samples(t, y, match):
    with pytest.raises(InputError, match=match):
        finite_difference(t, y)


def test_finite_difference_is_exact_on_quadratics_at_any_spacing():
    t = np.cumsum(np.r_[0.0, np.random.default_rng(0).uniform(0.1, 1.0, 12)])
    y = np.column_stack([3 * t**2 - t + 2, -t**2])
    np.testing.assert_allclose(finite_difference(t, y, 1), np.column_stack([6 * t - 1, -2 * t]), rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(finite_difference(t, y, 2), np.tile([6.0, -2.0], (13, 1)), rtol=1e-8)
    np.testing.assert_array_equal(finite_difference(t, y, 0), y)
    with pytest.raises(InputError, match="order must be an integer >= 0"):
        finite_difference(t, y, 1.5)


def test_time_stamps_beyond_1e150_and_huge_orders_are_named():
    # issue 15 (catalogue): t at 1e160 overflowed in tau**2 (DMP.fit), order=10**9 looped
    t = np.linspace(0, 1, 10)
    with pytest.raises(InputError, match="t: value"):
        Demo(t * 1e160, np.ones((10, 2)))
    with pytest.raises(InputError, match="order"):
        finite_difference(t, t, order=10**9)
