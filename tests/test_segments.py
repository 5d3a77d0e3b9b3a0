"""Tests of occtrl.models.segments and its C kernel (occtrl.models._hsmm_kernel): the two
implementations of the explicit-duration recursion agree, and the data-chosen duration cap
of HSMM(max_duration=None) leaves the fitted model where the full cap puts it."""

import warnings

import numpy as np
import pytest

from occtrl.models import HSMM, _hsmm_kernel
from occtrl.models.segment_recursions import _segment_forward_backward_log
from occtrl.models.segments import duration_pmf, scaled_likelihoods, segment_forward, segment_forward_backward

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


def _brute_force(log_b, length, pi, A, pmf):
    """Every segmentation of the first ``length`` steps (last segment ends at the last step):
    log p(X), state posteriors, expected first states, transitions and durations."""
    K, D = pmf.shape
    paths = []  # (log prob, [(state, start, duration)])

    def extend(t, segs, logp):
        if t == length:
            paths.append((logp, segs))
            return
        for k in range(K):
            head = np.log(pi[k]) if not segs else np.log(A[segs[-1][0], k])
            for d in range(1, min(D, length - t) + 1):
                lp = logp + head + np.log(pmf[k, d - 1]) + log_b[t : t + d, k].sum()
                if np.isfinite(lp):
                    extend(t + d, segs + [(k, t, d)], lp)

    with np.errstate(divide="ignore"):
        extend(0, [], 0.0)
    lps = np.array([lp for lp, _ in paths])
    ll = np.logaddexp.reduce(lps)
    w = np.exp(lps - ll)
    gamma, init, trans, dur = np.zeros((length, K)), np.zeros(K), np.zeros((K, K)), np.zeros((K, D))
    for wi, (_, segs) in zip(w, paths):
        init[segs[0][0]] += wi
        for (k, s, d), nxt in zip(segs, segs[1:] + [None]):
            gamma[s : s + d, k] += wi
            dur[k, d - 1] += wi
            if nxt is not None:
                trans[k, nxt[0]] += wi
    return ll, gamma, init, trans, dur


def _assert_enumerated(result, log_b, lengths, pi, A, pmf):
    """``segment_forward_backward``'s outputs on a batch equal the enumeration's, sequence by
    sequence (log p(X), posteriors, zero after the end) and summed (transitions, first
    states, durations)."""
    ll, gamma, trans, init, dur = result
    K, D = pmf.shape
    sums = [np.zeros((K, K)), np.zeros(K), np.zeros((K, D))]
    for m, n in enumerate(lengths):
        ll_m, gamma_m, init_m, trans_m, dur_m = _brute_force(log_b[m], n, pi, A, pmf)
        np.testing.assert_allclose(ll[m], ll_m, rtol=1e-12)
        np.testing.assert_allclose(gamma[m, :n], gamma_m, rtol=1e-9, atol=1e-12)
        np.testing.assert_array_equal(gamma[m, n:], 0.0)
        for total, x in zip(sums, (trans_m, init_m, dur_m)):
            total += x
    for got, ref in zip((trans, init, dur), sums):
        np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("backend", ["kernel", "numpy"])
def test_forward_backward_equals_brute_force(monkeypatch, backend):
    """Three sequences of different lengths (garbage after each end), emissions spread over
    40 nats on offsets of hundreds, durations 1..4 (support from d = 1), full transitions:
    every output against the enumeration of all segmentations."""
    if backend == "numpy":
        _numpy(monkeypatch)
    elif _hsmm_kernel.lib() is None:
        pytest.skip("no C compiler")
    rng = np.random.default_rng(7)
    K, D, lengths = 3, 4, np.array([7, 5, 3])
    log_b = -40.0 * rng.random((3, 7, K)) - 300.0 * rng.random((3, 7, 1))
    for m, n in enumerate(lengths):
        log_b[m, n:] = 1e3 * rng.standard_normal((7 - n, K))  # any value after an end
    pi, A = rng.dirichlet(np.ones(K)), rng.dirichlet(np.ones(K), size=K)
    pmf = rng.dirichlet(np.ones(D), size=K)
    _assert_enumerated(segment_forward_backward(log_b, lengths, pi, A, pmf), log_b, lengths, pi, A, pmf)
    # integer start probabilities are read as floats
    left_right = np.eye(K, k=1)
    left_right[-1, -1] = 1.0
    a = segment_forward_backward(log_b, lengths, [1, 0, 0], left_right, pmf)
    b = segment_forward_backward(log_b, lengths, np.array([1.0, 0.0, 0.0]), left_right, pmf)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)


def test_log_domain_pass_equals_brute_force():
    """The log-domain fallback alone, on random emissions, transitions and durations (one
    duration impossible), against the enumeration; an impossible sequence gives -inf, zeros."""
    rng = np.random.default_rng(11)
    K, D, n = 3, 4, 7
    lb = -60.0 * rng.random((n, K))
    pi, A = rng.dirichlet(np.ones(K)), rng.dirichlet(np.ones(K), size=K)
    pmf = rng.dirichlet(np.ones(D), size=K)
    pmf[1, 0] = 0.0
    pmf /= pmf.sum(1, keepdims=True)
    log_p, gamma, trans, init, dur = _segment_forward_backward_log(lb, pi, A, pmf)
    ll, gamma_r, init_r, trans_r, dur_r = _brute_force(lb, n, pi, A, pmf)
    np.testing.assert_allclose(log_p, ll, rtol=1e-12)
    for got, ref in ((gamma, gamma_r), (trans, trans_r), (init, init_r), (dur, dur_r)):
        np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-12)
    left_right = np.array([[0.0, 1.0], [0.0, 0.0]])  # 2 states of at most 3 steps: 8 cannot be covered
    log_p, *rest = _segment_forward_backward_log(np.zeros((8, 2)), np.array([1.0, 0.0]), left_right, np.full((2, 3), 1 / 3))
    assert log_p == -np.inf and all(np.array_equal(x, np.zeros_like(x)) for x in rest)


@pytest.mark.parametrize("backend", ["kernel", "numpy"])
def test_impossible_sequence_has_no_nan(monkeypatch, backend):
    # left-right, two states of at most 3 steps: 8 steps cannot be covered (forward mass 0)
    if backend == "numpy":
        _numpy(monkeypatch)
    pmf = np.full((2, 3), 1 / 3)
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    ll, gamma, trans, init, dur = segment_forward_backward(np.zeros((1, 8, 2)), np.array([8]), np.array([1.0, 0.0]), A, pmf)
    assert ll[0] == -np.inf
    for x in (gamma, trans, init, dur):
        assert np.isfinite(x).all()
    # the forward pass with durations of exactly 3: steps 6, 7 have no mass (exactly); their
    # normalizer is taken as 1 (log 0)
    pmf3 = np.zeros((2, 3))
    pmf3[:, 2] = 1.0
    ends, starts, filt, log_z = segment_forward(np.ones((8, 1, 2)), np.array([1.0, 0.0]), A, pmf3)
    np.testing.assert_array_equal(filt[:6, 0], np.repeat(np.eye(2), 3, axis=0))
    np.testing.assert_array_equal(filt[6:], 0.0)
    np.testing.assert_array_equal(log_z[6:], 0.0)
    assert np.isfinite(ends).all() and np.isfinite(starts).all()


def test_emission_floor_keeps_a_forced_state_possible():
    # the only path ends in state 1, 800 nats below state 0 at the last step: exp(-800)
    # underflows, the floor at exp(-600) (relative to the best state) keeps the path
    pmf = np.zeros((2, 3))
    pmf[0, 2], pmf[1, 0] = 1.0, 1.0  # state 0 lasts 3 steps, state 1 one
    log_b = np.zeros((1, 4, 2))
    log_b[0, 3, 1] = -800.0
    ll, gamma, *_ = segment_forward_backward(log_b, np.array([4]), np.array([1.0, 0.0]), np.array([[0.0, 1.0], [1.0, 0.0]]), pmf)
    np.testing.assert_allclose(ll[0], -600.0, rtol=1e-12)
    np.testing.assert_allclose(gamma[0], [[1, 0], [1, 0], [1, 0], [0, 1]], atol=1e-12)


@pytest.mark.parametrize("backend", ["kernel", "numpy"])
def test_forced_state_far_below_the_best_on_two_steps(monkeypatch, backend):
    """The only path is state 0 for two steps, then state 1 for two steps 400 nats below
    state 0: the scaled backward values of state 0 on steps 2, 3 (ruled out by the past,
    favoured by the emissions) reach e^800 and overflow; that sequence is redone in logs, the
    others of a batch (random emissions; like the first but 300 nats down: e^600, no
    overflow) keep the scaled passes. Every output against the enumeration of all
    segmentations."""
    if backend == "numpy":
        _numpy(monkeypatch)
    rng = np.random.default_rng(3)
    K, D = 2, 4
    pmf = np.zeros((K, D))
    pmf[:, 1] = 1.0  # duration 2
    pmf_b = rng.dirichlet(np.ones(D), size=K)
    log_b = -20.0 * rng.random((3, 6, K))
    log_b[0, :4], log_b[2, :4] = 0.0, 0.0
    log_b[0, 2:4, 1], log_b[2, 2:4, 1] = -400.0, -300.0
    lengths, pi, A = np.array([4, 6, 4]), np.array([1.0, 0.0]), np.array([[0.0, 1.0], [1.0, 0.0]])
    with np.errstate(over="ignore", invalid="ignore"):
        ll, gamma, trans, init, dur = segment_forward_backward(log_b[:1, :4], lengths[:1], pi, A, pmf)
    np.testing.assert_allclose(ll[0], -800.0, rtol=1e-12)
    np.testing.assert_allclose(gamma[0], [[1, 0], [1, 0], [0, 1], [0, 1]], atol=1e-12)
    np.testing.assert_allclose(trans, [[0, 1], [0, 0]], atol=1e-12)
    np.testing.assert_allclose(init, [1, 0], atol=1e-12)
    np.testing.assert_allclose(dur, [[0, 1, 0, 0], [0, 1, 0, 0]], atol=1e-12)
    # in a batch, with this model (sequence 0 redone in logs) and with full transitions and
    # durations 1..4 (state 0 is then possible on steps 2, 3: no overflow)
    for P, A_m in ((pmf, A), (pmf_b, np.array([[0.3, 0.7], [0.6, 0.4]]))):
        with np.errstate(over="ignore", invalid="ignore"):
            result = segment_forward_backward(log_b, lengths, pi, A_m, P)
        _assert_enumerated(result, log_b, lengths, pi, A_m, P)


@pytest.mark.parametrize("backend", ["kernel", "numpy"])
def test_end_less_likely_than_exp_minus_700_uses_log_products(monkeypatch, backend):
    """Two alternating states whose durations are 3 with probability 1e-153 (else 20): six
    steps are 3 + 3, p(X) = 1e-306 < e^-700. The posterior products then go through logs; the
    closed form is one segmentation."""
    if backend == "numpy":
        _numpy(monkeypatch)
    pmf = np.zeros((2, 20))
    pmf[:, 2], pmf[:, 19] = 1e-153, 1.0 - 1e-153
    ll, gamma, trans, init, dur = segment_forward_backward(
        np.zeros((1, 6, 2)), np.array([6]), np.array([1.0, 0.0]), np.array([[0.0, 1.0], [1.0, 0.0]]), pmf
    )
    np.testing.assert_allclose(ll[0], np.log(1e-153) * 2, rtol=1e-12)
    np.testing.assert_allclose(gamma[0], np.repeat(np.eye(2), 3, axis=0), atol=1e-12)
    np.testing.assert_allclose(trans, [[0, 1], [0, 0]], atol=1e-12)
    np.testing.assert_allclose(init, [1, 0], atol=1e-12)
    expect = np.zeros((2, 20))
    expect[:, 2] = 1.0
    np.testing.assert_allclose(dur, expect, atol=1e-12)


def test_duration_pmf_closed_forms():
    D = 30
    d = np.arange(1, D + 1)
    mean, var = np.array([5.0, 12.0]), np.array([4.0, 30.0])
    g = np.exp(-0.5 * (d[None] - mean[:, None]) ** 2 / var[:, None])
    g[g < 1e-16 * g.max(1, keepdims=True)] = 0.0  # per row
    np.testing.assert_allclose(duration_pmf("gaussian", mean, var, D), g / g.sum(1, keepdims=True), rtol=1e-12, atol=1e-300)
    lm, lv = np.array([np.log(4.0), np.log(10.0)]), np.array([0.1, 0.5])
    ln = np.exp(-0.5 * (np.log(d)[None] - lm[:, None]) ** 2 / lv[:, None]) / d[None]  # density of d
    ln[ln < 1e-16 * ln.max(1, keepdims=True)] = 0.0
    np.testing.assert_allclose(duration_pmf("lognormal", lm, lv, D), ln / ln.sum(1, keepdims=True), rtol=1e-12, atol=1e-300)
    # a mode far outside 1..D: normalized in logs, no NaN; all mass at the nearest end
    p = duration_pmf("gaussian", np.array([-200.0]), np.array([1.0]), D)
    np.testing.assert_array_equal(p[0, :1], 1.0)
    np.testing.assert_array_equal(p[0, 1:], 0.0)


def test_duration_pmf_cutoff_is_per_row():
    # a sharp row (max ~0.5) and a broad one (max ~0.05): the cutoff is relative to each
    # row's own maximum (the case is chosen so that a global maximum would cut more)
    D = 200
    p = duration_pmf("gaussian", np.array([3.0, 100.0]), np.array([0.5, 60.0]), D)
    row = np.exp(-0.5 * (np.arange(1, D + 1) - 100.0) ** 2 / 60.0)
    row /= row.sum()
    keep = row >= 1e-16 * row.max()
    assert (~keep).any() and (keep != (row >= 1e-16 * p.max())).any() and (keep != (row >= 1e-16 / row.max())).any()
    np.testing.assert_array_equal(p[1] > 0, keep)
    np.testing.assert_allclose(p.sum(1), 1.0, rtol=1e-15)


def test_scaled_likelihoods_closed_form():
    # exp(log b - max_k log b) per step, floored at exp(-600) below the best state
    log_b = np.array([[[-1.0, -3.0, -1000.0]], [[5.0, 5.0, 4.0]]])
    expect = np.exp(np.array([[[0.0, -2.0, -600.0]], [[0.0, 0.0, -1.0]]]))
    np.testing.assert_array_equal(scaled_likelihoods(log_b), expect)
