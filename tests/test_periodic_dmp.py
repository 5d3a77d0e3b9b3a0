"""Periodic DMP: keeps its period (limit cycle), reproduces the cycle, scales in time and space."""

import numpy as np
import pytest

from occtrl.exceptions import InputError
from occtrl.models.periodic_dmp import PeriodicDMP, estimate_period

PERIOD = 1.3


def _signal(t):
    w = 2 * np.pi / PERIOD
    return np.column_stack([np.sin(w * t) + 0.3 * np.sin(3 * w * t + 0.4) + 2.0, np.cos(w * t) * (1 + 0.2 * np.cos(2 * w * t)) - 1.0])


def _periods(t, x):
    """Periods from upward mean crossings (linear interpolation)."""
    y = x - x.mean()
    i = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    tc = t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])
    return np.diff(tc)


@pytest.fixture(scope="module")
def demo():
    t = np.linspace(0, 2 * PERIOD, 600)
    return t, _signal(t)


@pytest.fixture(scope="module")
def pdmp(demo):
    return PeriodicDMP(n_basis=40).fit([demo], period=PERIOD)


def test_estimate_period(demo):
    assert estimate_period(*demo) == pytest.approx(PERIOD, rel=5e-3)


def test_reproduces_the_cycle(pdmp):
    t, x, _ = pdmp.rollout(T=2000, duration=4 * PERIOD, full=True)
    ref = _signal(t)
    assert np.sqrt(np.mean((x - ref) ** 2)) < 0.02


@pytest.mark.parametrize("period", [None, 0.65, 2.6])
def test_keeps_its_period_from_any_start(pdmp, period):
    P = PERIOD if period is None else period
    # start far off the cycle, at rest: the transient dies out, the period stays exact
    t, x, _ = pdmp.rollout(T=6000, duration=12 * P, period=period, start=[5.0, 3.0], start_velocity=[0.0, 0.0], full=True)
    late = t > 4 * P
    for d in range(2):
        p = _periods(t[late], x[late, d])
        np.testing.assert_allclose(p, P, rtol=2e-3)
    # and the late cycle repeats itself
    n = int(round(P / (t[1] - t[0])))
    tail = x[-3 * n:]
    assert np.abs(tail[n:] - tail[:-n]).max() < 1e-3 * np.ptp(x[late], axis=0).max() + 5e-3


def test_spatial_scaling(pdmp):
    base = pdmp.rollout(T=500)
    new = pdmp.rollout(T=500, anchor=[0.0, 0.0], amplitude=2 * pdmp.amplitude_)
    np.testing.assert_allclose(new, 2 * (base - pdmp.anchor_), atol=1e-9)


def test_period_estimated_when_not_given(demo):
    m = PeriodicDMP(n_basis=30).fit([demo])
    assert m.period_ == pytest.approx(PERIOD, rel=5e-3)


def test_lwr_variant_and_weights(demo, pdmp):
    m = PeriodicDMP(n_basis=60, regression="lwr").fit([demo], period=PERIOD)
    t, x, _ = m.rollout(T=1000, duration=2 * PERIOD, full=True)
    assert np.sqrt(np.mean((x - _signal(t)) ** 2)) < 0.1
    w = pdmp.weights
    m2 = PeriodicDMP(n_basis=40).fit([demo], period=PERIOD)
    m2.weights = w
    np.testing.assert_allclose(m2.rollout(T=200), pdmp.rollout(T=200))


def test_bad_input(demo):
    t, x = demo
    with pytest.raises(InputError, match="constant in dimension 1"):
        PeriodicDMP().fit([(t, np.column_stack([x[:, 0], np.ones_like(t)]))], period=PERIOD)
    with pytest.raises(InputError):
        PeriodicDMP().fit([demo], period=-1.0)
    xn = x.copy()
    xn[4, 0] = np.nan
    with pytest.raises(InputError, match="sample 4"):
        PeriodicDMP().fit([(t, xn)], period=PERIOD)
    xc = x.copy()
    PeriodicDMP().fit([(t, xc)], period=PERIOD)
    np.testing.assert_array_equal(xc, x)


@pytest.mark.parametrize(
    "t, x, match",
    [
        (np.r_[0.0, np.linspace(0, 1, 99)], np.sin(np.linspace(0, 20, 100)), "not increasing at sample 1"),
        (np.linspace(0, 1, 90), np.sin(np.linspace(0, 20, 100)), "90 time stamps for 100 samples"),
        (np.linspace(0, 1, 100), np.r_[np.sin(np.linspace(0, 20, 99)), np.nan], "non-finite value .nan. at sample 99"),
        (np.r_[np.linspace(0, 1, 99), np.nan], np.sin(np.linspace(0, 20, 100)), "non-finite t"),
        (np.linspace(0, 1, 3), np.ones(3), "at least 4 samples"),
    ],
)
def test_estimate_period_rejects_bad_samples(t, x, match):
    with pytest.raises(InputError, match=match):
        estimate_period(t, x)


@pytest.mark.parametrize("bad", ["abc", [[[1.0, 2.0], [3.0]]], [np.array([["a", "b"]] * 20)]])
def test_strings_and_ragged_demos_rejected_clearly(bad):
    with pytest.raises(InputError, match="string|numeric array|expected demonstrations"):
        PeriodicDMP(10).fit(bad, period=1.0)


def test_reference_time_step(pdmp):
    ref = pdmp.reference(101, dt=0.01)
    np.testing.assert_allclose(ref.dt, 0.01)
    np.testing.assert_allclose(ref.mu, pdmp.rollout(101, duration=1.0), rtol=1e-12)
    np.testing.assert_allclose(pdmp.reference(51).dt, 5 * pdmp.period_ / 50)
    with pytest.raises(InputError, match="T must be an integer >= 2"):
        pdmp.reference(2.5)


def test_period_and_stiffness_are_named_errors():
    # issue 15 (catalogue): period="abc" a raw float() error, 1e300 an OverflowError
    t = np.linspace(0, 1, 40)
    x = np.column_stack([np.sin(2 * np.pi * t)] * 2)
    for period in ("abc", 1e300, 1 + 1j, np.nan):
        with pytest.raises(InputError, match="period"):
            PeriodicDMP(10).fit([(t, x)], period=period)
    with pytest.raises(InputError, match="stiffness"):
        PeriodicDMP(10, stiffness="abc")
    model = PeriodicDMP(10).fit([(t, x)], period=1.0)
    with pytest.raises(InputError, match="period"):
        model.rollout(40, period="abc")
