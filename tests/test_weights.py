"""Cost-to-weight maps (eq. 64-65) pinned against closed forms and brute force."""

import numpy as np
import pytest

from occtrl.exceptions import InputError
from occtrl.refine.weights import cem_weights, cost_to_go, pibb_weights, power_weights, time_weights


def test_pibb_closed_form_and_equal_costs():
    c = np.array([3.0, 1.0, 2.0, 5.0])
    w = pibb_weights(c, eliteness=10)
    e = np.exp(-10 * (c - 1.0) / 4.0)
    np.testing.assert_allclose(w, e / e.sum(), rtol=1e-14)
    # hand values: exp(-5), 1, exp(-2.5), exp(-10), normalized
    z = np.exp(-5) + 1 + np.exp(-2.5) + np.exp(-10)
    np.testing.assert_allclose(w, np.array([np.exp(-5), 1.0, np.exp(-2.5), np.exp(-10)]) / z, rtol=1e-14)
    np.testing.assert_allclose(pibb_weights(np.full(5, 2.0)), np.full(5, 0.2))
    # eliteness h: the weight of the best sample grows with h, the range normalization
    # makes the map invariant to shifting and scaling the costs
    np.testing.assert_allclose(pibb_weights(7.0 + 3.0 * c, 4.0), pibb_weights(c, 4.0), rtol=1e-14)
    assert pibb_weights(c, 20.0)[1] > pibb_weights(c, 10.0)[1] > pibb_weights(c, 1.0)[1]
    np.testing.assert_allclose(pibb_weights(c, 0.0), np.full(4, 0.25))


def test_pibb_per_column_and_nonfinite():
    C = np.array([[1.0, 4.0], [3.0, np.inf], [2.0, 2.0]])
    W = pibb_weights(C, eliteness=2.0)
    for j in range(2):
        col = C[:, j]
        ok = np.isfinite(col)
        lo, hi = col[ok].min(), col[ok].max()
        e = np.where(ok, np.exp(-2.0 * (np.where(ok, col, 0) - lo) / (hi - lo)), 0.0)
        np.testing.assert_allclose(W[:, j], e / e.sum(), rtol=1e-14)
    assert W[1, 1] == 0.0
    with pytest.raises(InputError, match="non-finite"):
        pibb_weights(np.array([[1.0, np.nan], [2.0, np.nan]]))


def test_power_is_the_exponentiated_return():
    c = np.array([0.3, 0.1, 0.7])
    r = np.exp(-10.0 * (c - 0.1) / 0.6)  # r_n = exp(-h c~_n), c~ normalized to [0, 1]
    np.testing.assert_allclose(power_weights(c), r / r.sum(), rtol=1e-14)


def test_cem_closed_form_ties_columns_and_nonfinite():
    c = np.array([4.0, np.nan, 1.0, 3.0, 2.0])
    np.testing.assert_array_equal(cem_weights(c, 2), [0, 0, 0.5, 0, 0.5])
    np.testing.assert_array_equal(cem_weights(c, 1), [0, 0, 1, 0, 0])
    # more elites than finite costs: the finite ones share the weight
    np.testing.assert_allclose(cem_weights(c, 5), [0.25, 0, 0.25, 0.25, 0.25])
    # ties go to the earlier sample
    np.testing.assert_array_equal(cem_weights(np.array([2.0, 1.0, 1.0, 1.0]), 2), [0, 0.5, 0.5, 0])
    # (N, T): per column, equal to the 1-D map of each column
    C = np.random.default_rng(0).normal(size=(7, 4))
    W = cem_weights(C, 3)
    for j in range(4):
        np.testing.assert_array_equal(W[:, j], cem_weights(C[:, j], 3))
        assert set(np.flatnonzero(W[:, j])) == set(np.argsort(C[:, j])[:3])
    w = pibb_weights(c)
    assert w[1] == 0 and np.isclose(w.sum(), 1.0)
    with pytest.raises(InputError, match="non-finite"):
        pibb_weights(np.full(3, np.inf))


@pytest.mark.parametrize("bad", [0, -1, 6, 2.5, float("nan"), float("inf"), "3", True, None])
def test_cem_rejects_elite_counts_outside_the_samples(bad):
    # issue 15 item 15: n_elite 0 or > N was silently clamped
    with pytest.raises(InputError, match="n_elite"):
        cem_weights(np.arange(5.0), bad)


def test_cem_optimizer_rejects_bad_elites():
    from occtrl.refine import CEM

    with pytest.raises(InputError, match="n_elite"):
        CEM(np.zeros(2), 1.0, n_elite=0, n_samples=10)
    with pytest.raises(InputError, match="n_elite"):
        CEM(np.zeros(2), 1.0, n_elite=11, n_samples=10)
    assert CEM(np.zeros(2), 1.0, n_elite=10.0, n_samples=10).n_elite == 10


@pytest.mark.parametrize("T", [2, 3, 4, 7, 100])
def test_time_weights_follow_eq65(T):
    # issue 15 item 18b: w_t = (T - t) / sum_{s=1}^{T} (T - s), t = 1..T: the last step gets 0
    t = np.arange(1, T + 1)
    expected = (T - t) / sum(T - s for s in range(1, T + 1))
    np.testing.assert_allclose(time_weights(T), expected, rtol=1e-14)
    assert time_weights(T)[-1] == 0.0 and time_weights(T).sum() == pytest.approx(1.0, abs=1e-14)


def test_time_weights_small_cases_and_errors():
    np.testing.assert_allclose(time_weights(4), np.array([3, 2, 1, 0]) / 6)
    np.testing.assert_array_equal(time_weights(2), [1.0, 0.0])
    np.testing.assert_array_equal(time_weights(1), [1.0])  # the sum of eq. 65 is 0: one step
    for bad in (0, -3, 2.5, "4"):
        with pytest.raises(InputError, match="T"):
            time_weights(bad)


def test_cost_to_go_brute_force():
    np.testing.assert_array_equal(cost_to_go(np.array([[1.0, 2.0, 3.0]])), [[6.0, 5.0, 3.0]])
    c = np.random.default_rng(1).normal(size=(4, 9))
    S = cost_to_go(c)
    for n in range(4):
        for t in range(9):
            assert S[n, t] == pytest.approx(sum(c[n, s] for s in range(t, 9)), abs=1e-12)


def test_bad_costs_and_settings_are_named_errors():
    # issue 15: strings and ragged lists reached float() (raw ValueError), a NaN eliteness
    # or NaN step costs returned NaN weights / cost-to-go silently
    for bad in ("abc", [[1.0, 2.0], [3.0]], None, 1.0, np.empty(0)):
        with pytest.raises(InputError, match="costs"):
            cem_weights(bad, 1)
        with pytest.raises(InputError, match="costs"):
            pibb_weights(bad)
    for h in (np.nan, np.inf, -1.0, None):
        with pytest.raises(InputError, match="eliteness"):
            pibb_weights(np.arange(4.0), h)
        with pytest.raises(InputError, match="eliteness"):
            power_weights(np.arange(4.0), h)
    for bad in (np.array([[1.0, np.nan]]), np.array([[np.inf, 1.0]]), None, np.ones(3), np.empty((0, 3))):
        with pytest.raises(InputError, match="step_costs"):
            cost_to_go(bad)
    with pytest.raises(InputError, match="T"):
        time_weights(10**9)


def test_cem_ties_by_sample_order_on_many_samples():
    # beyond ~16 samples numpy's default sort is not stable: the tie rule needs the stable one
    c = np.random.default_rng(1).integers(0, 3, 300).astype(float)
    w = cem_weights(c, 50)
    lowest = [n for n in range(300) if c[n] == 0.0][:50]  # the first 50 zeros in sample order
    assert (c == 0.0).sum() > 50
    np.testing.assert_array_equal(np.flatnonzero(w), lowest)


def test_cem_shares_per_column_when_few_are_finite():
    # column 1 has one finite cost: it alone gets the weight, whatever the other column has
    C = np.array([[1.0, np.nan], [2.0, np.nan], [3.0, 1.0]])
    np.testing.assert_array_equal(cem_weights(C, 2), [[0.5, 0.0], [0.5, 0.0], [0.0, 1.0]])


def test_cem_rejects_a_scalar_cost():
    with pytest.raises(InputError, match=r"^costs: expected shape \(N,\) or \(N, T\) with N >= 1 samples, got \(\)"):
        cem_weights(np.float64(3.0), 1)


def test_weights_are_computed_in_double():
    # float32 costs are up-cast first: the weights equal those of the same values in float64
    c = np.random.default_rng(2).normal(size=(6, 3)).astype(np.float32)
    for f in (pibb_weights, lambda x: cem_weights(x, 2)):
        got = f(c)
        assert got.dtype == np.float64
        np.testing.assert_allclose(got, f(c.astype(float)), rtol=1e-15, atol=0)
    S = cost_to_go(c)
    assert S.dtype == np.float64 and cost_to_go(np.array([[1, 2, 3]])).dtype == np.float64
    np.testing.assert_array_equal(S, cost_to_go(c.astype(float)))


def test_pibb_is_shift_invariant_far_from_zero():
    # exp(-h (c - min c) / range): the offset min c cancels before exp, so costs near 1e6
    # give the weights of costs near 0 (no underflow of every exp to 0)
    c = np.array([0.0, 1.0, 2.0, 0.5])
    np.testing.assert_allclose(pibb_weights(c + 1e6, 10.0), pibb_weights(c, 10.0), rtol=1e-9)


def test_power_uses_its_eliteness():
    c = np.array([0.3, 0.1, 0.7])
    r = np.exp(-3.0 * (c - 0.1) / 0.6)
    np.testing.assert_allclose(power_weights(c, 3.0), r / r.sum(), rtol=1e-14)


def test_count_messages_name_the_range():
    with pytest.raises(InputError, match=r"^T \(time steps\) must be an integer >= 1, got 0$"):
        time_weights(0)
    with pytest.raises(InputError, match=r"^n_elite \(elites among the samples\) must be an integer in \[1, 5\], got 6$"):
        cem_weights(np.arange(5.0), n_elite=6)


def test_pibb_default_eliteness_is_10():
    c = np.array([0.3, 0.1, 0.7])
    r = np.exp(-10.0 * (c - 0.1) / 0.6)
    np.testing.assert_allclose(pibb_weights(c), r / r.sum(), rtol=1e-14)
