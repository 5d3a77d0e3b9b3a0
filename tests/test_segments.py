"""Tests of occtrl.models.segments and its C kernel (occtrl.models._hsmm_kernel): the two
implementations of the explicit-duration recursion agree, and the data-chosen duration cap
of HSMM(max_duration=None) leaves the fitted model where the full cap puts it."""

import warnings

import numpy as np
import pytest

from occtrl.models import HSMM, _hsmm_kernel
from occtrl.models.segments import segment_forward, segment_forward_backward

needs_kernel = pytest.mark.skipif(_hsmm_kernel.lib() is None, reason="no C compiler: the numpy recursion is the only one")


def _case(seed, K=4, D=30, lengths=(120, 90, 60), left_right=False):
    rng = np.random.default_rng(seed)
    M, T = len(lengths), max(lengths)
    log_b = -25.0 * rng.random((M, T, K))  # likelihoods spread over 25 nats
    if left_right:
        pi, A = np.eye(K)[0], np.eye(K, k=1)
        A[-1, -1] = 0.0
    else:
        pi, A = rng.dirichlet(np.ones(K)), rng.random((K, K))
        np.fill_diagonal(A, 0.0)
        A /= A.sum(1, keepdims=True)
    pmf = rng.dirichlet(np.ones(D), size=K)
    pmf[:, :3] = 0.0  # durations below 4 impossible, other supports differ per state
    pmf[1, 20:] = 0.0
    pmf /= pmf.sum(1, keepdims=True)
    return log_b, np.array(lengths), pi, A, pmf


def _numpy(monkeypatch):
    monkeypatch.setattr(_hsmm_kernel, "lib", lambda: None)


@needs_kernel
@pytest.mark.parametrize("left_right", [False, True])
def test_kernel_equals_numpy_recursion(monkeypatch, left_right):
    """The C passes (lazily scaled windows) and the numpy loops agree to rounding.

    The left-right case follows its states in blocks of 20 steps, as data do (random
    emissions, where most states are nearly dead, are the next test's: there both agree
    with an 80-bit oracle to 1e-9 relative, not to each other's 1e-10)."""
    log_b, lengths, pi, A, pmf = _case(1, left_right=left_right)
    if left_right:
        log_b, lengths = log_b[:, :80].copy(), np.array([80, 70, 60])
        for k in range(4):
            log_b[:, 20 * k : 20 * k + 20, k] += 20.0
    c = segment_forward_backward(log_b, lengths, pi, A, pmf)
    assert np.isfinite(c[0]).all()
    bt = np.exp(log_b - log_b.max(-1, keepdims=True)).swapaxes(0, 1)
    fc = segment_forward(bt, pi, A, pmf)
    _numpy(monkeypatch)
    n = segment_forward_backward(log_b, lengths, pi, A, pmf)
    fn = segment_forward(bt, pi, A, pmf)
    for a, b in zip(c, n):
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-12)
    for a, b in zip(fc, fn):
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-12)


def _remaining_duration_forward(bt, pi, A, pmf):
    """Oracle: the filtered state probabilities by the other explicit-duration forward (over
    (state, remaining duration) pairs, no subtraction), in 80-bit extended precision."""
    T, M, K = bt.shape
    L = np.longdouble
    P, AL = pmf.astype(L), A.astype(L)
    out = np.empty((T, M, K), dtype=L)
    for m in range(M):
        alpha = pi.astype(L)[:, None] * P * bt[0, m].astype(L)[:, None]  # (K, remaining)
        alpha /= alpha.sum()
        out[0, m] = alpha.sum(1)
        for t in range(1, T):
            nxt = np.zeros_like(alpha)
            nxt[:, :-1] = alpha[:, 1:]  # one step less to go
            nxt += (alpha[:, 0] @ AL)[:, None] * P  # the segments that ended start new ones
            nxt *= bt[t, m].astype(L)[:, None]
            alpha = nxt / nxt.sum()
            out[t, m] = alpha.sum(1)
    return out


@pytest.mark.skipif(np.finfo(np.longdouble).eps > 1e-18, reason="no extended precision for the oracle")
@pytest.mark.parametrize("implementation", ["kernel", "numpy"])
def test_filtered_mass_of_nearly_dead_states_is_accurate(monkeypatch, implementation):
    """A left-right model on random emissions spends most steps in states of mass 1e-20 to
    1e-250: the mass of a state's ongoing segments, its mass minus the one ending, would
    there be rounding residue (errors up to 1e37 times the value); the forward replaces the
    difference by the window's sum where its error bound passes 1e-10. Every filtered
    probability above 1e-250 matches the 80-bit oracle to 1e-9 relative."""
    if implementation == "kernel" and _hsmm_kernel.lib() is None:
        pytest.skip("no C compiler")
    if implementation == "numpy":
        _numpy(monkeypatch)
    log_b, lengths, pi, A, pmf = _case(3, lengths=(80, 80, 80), left_right=True)
    bt = np.exp(log_b - log_b.max(-1, keepdims=True)).swapaxes(0, 1).copy()
    ref = _remaining_duration_forward(bt, pi, A, pmf).astype(float)
    filt = segment_forward(bt, pi, A, pmf)[2]
    seen = ref > 1e-250
    assert (ref[seen] < 1e-20).sum() > 100  # the case does exercise nearly dead states
    np.testing.assert_allclose(filt[seen], ref[seen], rtol=1e-9, atol=0.0)


def test_unlikely_end_goes_through_the_log_products(monkeypatch):
    """Durations that make ending at the last sample extremely unlikely (e^-800): the
    posterior weights are formed in logs; they still sum to one, as brute force gives."""
    K, D, T = 2, 10, 12
    pi, A = np.array([1.0, 0.0]), np.array([[0.0, 1.0], [1.0, 0.0]])
    pmf = np.zeros((K, D))
    pmf[:, 5] = 1.0 - 1e-300  # durations 6, ...
    pmf[:, 2] = 1e-300  # ... or, with a tiny probability, 3: 12 = 6 + 3 + 3 needs two of them
    log_b = np.zeros((1, T, K))
    ll, gamma, trans, init, dur = segment_forward_backward(log_b, np.array([T]), pi, A, pmf)
    np.testing.assert_allclose(gamma[0].sum(1), 1.0)
    np.testing.assert_allclose(init, [1.0, 0.0])
    # the only segmentations of 12 steps into durations {3, 6}, alternating states from 0:
    # (6, 6) has probability pmf[5]^2, the ones with two 3s pmf[5] pmf[2]^2 (3 orders)
    p66 = pmf[0, 5] ** 2
    np.testing.assert_allclose(ll[0], np.log(p66 + 3 * pmf[0, 5] * pmf[0, 2] ** 2 + pmf[0, 2] ** 4), rtol=1e-12)
    np.testing.assert_allclose(dur.sum(), 2.0, rtol=1e-12)


def _hsmm_data(seed=0):
    rng = np.random.default_rng(seed)
    means = np.array([[0.0, 0.0], [3.0, 1.0], [6.0, -1.0], [9.0, 0.5]])
    seqs = []
    for _ in range(6):
        d = np.round(np.exp(rng.normal(np.log([25, 40, 30, 35]), 0.2))).astype(int)
        states = np.repeat(np.arange(4), d)
        seqs.append(means[states] + 0.4 * rng.standard_normal((states.size, 2)))
    return seqs


def test_data_cap_is_a_high_quantile_and_changes_the_fit_by_less_than_1e_6():
    """The rule: the 1 - 1e-6 quantile of the broadest state's current duration
    distribution, and each state's own pmf cut where either tail holds less than 1e-6.
    The fitted model matches the one with the full cap (the longest sequence: no duration
    is excluded): log-likelihoods within 2e-6 nat per segment, parameters within 1e-6
    relative, mean durations within 1e-3 step."""
    seqs = _hsmm_data()
    T_max = max(len(s) for s in seqs)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rule = HSMM(4, duration="lognormal", max_iter=40, tol=0.0).fit(seqs)
        full = HSMM(4, duration="lognormal", max_duration=T_max, max_iter=40, tol=0.0).fit(seqs)
    assert rule.max_duration_ < T_max
    q = np.exp(rule.duration_mean_ + 4.753424 * np.sqrt(rule.duration_var_))  # ndtri(1 - 1e-6)
    assert rule.max_duration_ == int(np.ceil(q.max()))
    # each of the 24 segments loses at most 2e-6 of its duration probability (1e-6 per tail)
    np.testing.assert_allclose(rule.log_likelihood_history_, full.log_likelihood_history_, rtol=0, atol=24 * 2e-6)
    np.testing.assert_allclose(rule.means_, full.means_, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(rule.duration_mean_, full.duration_mean_, rtol=1e-6)
    # the mean of the truncated pmf moves by (tail mass 1e-6) x (tail distance ~100 steps)
    np.testing.assert_allclose(rule.expected_durations_, full.expected_durations_, rtol=0, atol=1e-3)
    np.testing.assert_allclose(rule.transmat_, full.transmat_, atol=1e-9)


def test_data_cap_on_lasa_snake_matches_the_full_cap():
    """The issue's case (LASA Snake, 5 x 1000 samples of [x, dx], K = 6, lognormal, 50
    iterations): the data rule (global cap and per-state tails, below 1/3 of the full
    support) fits the model the full cap (1000 steps) fits. Tolerances: log-likelihood
    within 2e-6 nat per segment (30 segments; measured 5.1e-5), means within 1e-9 of the
    data range (measured 2e-13), duration parameters within 1e-8 relative (measured 1e-13),
    mean durations of the truncated pmfs within 1e-3 step (measured 1.6e-4)."""
    import occtrl as oc

    seqs = oc.data.lasa("Snake")[:5].features(order=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rule = HSMM(6, duration="lognormal", max_iter=50, tol=0.0).fit(seqs)
        full = HSMM(6, duration="lognormal", max_duration=1000, max_iter=50, tol=0.0).fit(seqs)
    lo, hi = _hsmm_kernel.support(rule.duration_pmf_)
    assert (hi - lo + 1).sum() < 6 * 1000 / 3  # the recursion's cost: the per-state supports
    np.testing.assert_allclose(rule.log_likelihood_history_, full.log_likelihood_history_, rtol=0, atol=30 * 2e-6)
    extent = np.ptp(np.vstack(seqs), axis=0)
    np.testing.assert_array_less(np.abs(rule.means_ - full.means_) / extent, 1e-9)
    np.testing.assert_allclose(rule.duration_mean_, full.duration_mean_, rtol=1e-8)
    np.testing.assert_allclose(rule.duration_var_, full.duration_var_, rtol=1e-8)
    np.testing.assert_allclose(rule.expected_durations_, full.expected_durations_, rtol=0, atol=1e-3)


def test_gaussian_cap_rule():
    seqs = _hsmm_data(1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        h = HSMM(4, duration="gaussian", max_iter=10, tol=0.0).fit(seqs)
    q = h.duration_mean_ + 4.753424 * np.sqrt(h.duration_var_)
    assert h.max_duration_ == int(np.ceil(q.max()))
    assert h.duration_cap(10) == 10  # never beyond the longest sequence
