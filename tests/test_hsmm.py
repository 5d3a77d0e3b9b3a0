"""Tests of occtrl.models.hsmm: explicit-duration EM checked against brute force."""

import itertools
import warnings

import numpy as np
import pytest

from occtrl.exceptions import InputError
from occtrl.models import HSMM, Reference
from occtrl.models.hsmm import duration_pmf, segment_forward_backward


def _random_hsmm(seed, K=3, D=4):
    rng = np.random.default_rng(seed)
    pi = rng.dirichlet(np.ones(K))
    A = rng.random((K, K))
    np.fill_diagonal(A, 0.0)
    A /= A.sum(1, keepdims=True)
    pmf = rng.dirichlet(np.ones(D), size=K)
    return pi, A, pmf


def _enumerate(log_b, pi, A, pmf):
    """Every state path of a short sequence, split into segments (no self-transitions, so a
    path is one segmentation): log-likelihood and all expected counts by brute force."""
    T, K = log_b.shape
    D = pmf.shape[1]
    b = np.exp(log_b)
    P, gam, tr, ini, du = 0.0, np.zeros((T, K)), np.zeros((K, K)), np.zeros(K), np.zeros((K, D))
    for s in itertools.product(range(K), repeat=T):
        segs, start = [], 0
        for t in range(1, T + 1):
            if t == T or s[t] != s[t - 1]:
                segs.append((s[start], t - start))
                start = t
        if any(d > D for _, d in segs):
            continue
        p = pi[segs[0][0]] * np.prod(b[np.arange(T), list(s)])
        for i, (k, d) in enumerate(segs):
            p *= pmf[k, d - 1] * (A[segs[i - 1][0], k] if i else 1.0)
        P += p
        gam[np.arange(T), list(s)] += p
        ini[segs[0][0]] += p
        for i, (k, d) in enumerate(segs):
            du[k, d - 1] += p
            if i:
                tr[segs[i - 1][0], k] += p
    return np.log(P), gam / P, tr / P, ini / P, du / P


def test_segment_forward_backward_equals_enumeration():
    pi, A, pmf = _random_hsmm(1)
    rng = np.random.default_rng(2)
    lb0, lb1 = 3.0 * rng.standard_normal((7, 3)), 3.0 * rng.standard_normal((5, 3))
    log_b = np.zeros((2, 7, 3))
    log_b[0], log_b[1, :5] = lb0, lb1
    ll, gamma, trans, init, dur = segment_forward_backward(log_b, np.array([7, 5]), pi, A, pmf)
    r0, r1 = _enumerate(lb0, pi, A, pmf), _enumerate(lb1, pi, A, pmf)
    np.testing.assert_allclose(ll, [r0[0], r1[0]], rtol=1e-12)
    np.testing.assert_allclose(gamma[0], r0[1], atol=1e-12)
    np.testing.assert_allclose(gamma[1, :5], r1[1], atol=1e-12)
    assert np.all(gamma[1, 5:] == 0.0)
    np.testing.assert_allclose(trans, r0[2] + r1[2], atol=1e-12)
    np.testing.assert_allclose(init, r0[3] + r1[3], atol=1e-12)
    np.testing.assert_allclose(dur, r0[4] + r1[4], atol=1e-12)


def test_segment_forward_backward_equals_expanded_state_hmm():
    """Independent check: the HSMM as an HMM on (state, remaining duration) pairs, dense
    log-domain forward-backward, with the last segment ending at the last sample."""
    K, D, T = 3, 6, 40
    pi, A, pmf = _random_hsmm(3, K, D)
    rng = np.random.default_rng(4)
    log_b = -30.0 * rng.random((T, K))  # wide range of likelihoods
    n = K * D  # expanded state (k, r): state k with r + 1 steps left, r = 0..D-1
    E = np.zeros((n, n))
    for k in range(K):
        for r in range(1, D):
            E[k * D + r, k * D + r - 1] = 1.0
        for j in range(K):
            E[k * D, j * D : (j + 1) * D] = A[k, j] * pmf[j]
    with np.errstate(divide="ignore"):
        logE, lb = np.log(E), np.repeat(log_b, D, axis=1)
        la = np.log((pi[:, None] * pmf).ravel()) + lb[0]
        alphas = [la]
        for t in range(1, T):
            la = np.logaddexp.reduce(la[:, None] + logE, axis=0) + lb[t]
            alphas.append(la)
        end = np.full(n, -np.inf)
        end[::D] = 0.0  # only r = 0 (segment ends now) at the last sample
        betas = [end]
        for t in range(T - 2, -1, -1):
            betas.append(np.logaddexp.reduce(logE + lb[t + 1] + betas[-1], axis=1))
    betas = betas[::-1]
    ll_ref = np.logaddexp.reduce(alphas[-1] + end)
    post = np.exp(np.array(alphas) + np.array(betas) - ll_ref).reshape(T, K, D).sum(-1)
    ll, gamma, *_ = segment_forward_backward(log_b[None], np.array([T]), pi, A, pmf)
    np.testing.assert_allclose(ll[0], ll_ref, rtol=1e-12)
    np.testing.assert_allclose(gamma[0], post, atol=1e-10)


def _known_hsmm(duration="gaussian"):
    means = np.array([[0.0, 0.0], [4.0, 1.0], [8.0, -1.0]])
    cov = np.array([0.5 * np.eye(2)] * 3)
    if duration == "gaussian":
        dm, dv = np.array([20.0, 40.0, 30.0]), np.array([3.0, 5.0, 4.0]) ** 2
    else:
        dm, dv = np.log([20.0, 40.0, 30.0]), np.full(3, 0.15**2)
    init = {"means": means, "covariances": cov, "duration_mean": dm, "duration_var": dv}
    true = HSMM(3, duration=duration, max_duration=80, topology="left-right", init=init, max_iter=0)
    return true.fit([np.zeros((10, 2))])


@pytest.mark.parametrize("duration", ["gaussian", "lognormal"])
def test_fitted_durations_equal_the_sample_statistics_of_the_drawn_durations(duration):
    """Complete left-right draws (one segment per state, durations from the true pmf) with
    well separated emissions: the explicit-duration EM recovers the durations that were
    actually drawn. The oracle is their sample mean (Gaussian: mean of d, lognormal: mean
    of log d, as the M-step's maximum-likelihood estimates): within 0.1 step, so that a
    one-step error (e.g. an off-by-one duration support) fails."""
    true = _known_hsmm(duration)
    rng = np.random.default_rng(0)
    seqs, drawn = [], []
    for _ in range(12):
        d = [1 + rng.choice(80, p=true.duration_pmf_[k]) for k in range(3)]
        drawn.append(d)
        seqs.append(true._sample_emissions(np.repeat([0, 1, 2], d), rng))
    drawn = np.array(drawn, dtype=float)  # (12 sequences, 3 states)
    fit = HSMM(3, duration=duration, max_duration=80, max_iter=60, random_state=0).fit(seqs)
    if duration == "gaussian":
        np.testing.assert_allclose(fit.duration_mean_, drawn.mean(0), atol=0.1)
        np.testing.assert_allclose(fit.duration_var_, drawn.var(0) + fit.duration_reg, atol=0.1)
    else:  # exp(mean log d): the geometric mean, in steps
        np.testing.assert_allclose(np.exp(fit.duration_mean_), np.exp(np.log(drawn).mean(0)), atol=0.1)
        np.testing.assert_allclose(fit.duration_var_, np.log(drawn).var(0) + fit.duration_reg, atol=1e-3)
    order = np.argsort(fit.means_[:, 0])
    np.testing.assert_allclose(fit.means_[order], true.means_, atol=0.3)


def test_activation_sums_to_one_and_matches_online_steps():
    true = _known_hsmm()
    h = true.activation(150)
    np.testing.assert_allclose(h.sum(1), 1.0, atol=1e-12)
    # time-only activation of a left-right model: state 0 first, state 2 at the end
    assert h[0, 0] == 1.0 and np.argmax(h[-1]) == 2
    X, states = true.sample(120, random_state=1)
    part = X[:50]
    a = true.activation(120, observations=part)
    np.testing.assert_allclose(a.sum(1), 1.0, atol=1e-12)
    window = None
    for t in range(120):
        window, act = true.forward_step(window, part[t] if t < 50 else None)
        np.testing.assert_allclose(act, a[t], atol=1e-10)
    # the online estimate follows the true state on the observed part
    assert np.mean(np.argmax(a[:50], 1) == states[:50]) > 0.9


def test_em_never_decreases_and_left_right_structure_kept():
    true = _known_hsmm()
    seqs = [true.sample(90, random_state=s)[0] for s in range(4)]
    fit = HSMM(3, max_duration=60, max_iter=25, tol=0.0).fit(seqs)
    ll = np.array(fit.log_likelihood_history_)
    assert np.all(np.diff(ll) >= -1e-9 * np.abs(ll[1:]))
    np.testing.assert_array_equal(fit.transmat_, [[0, 1, 0], [0, 0, 1], [0, 0, 0]])
    np.testing.assert_array_equal(fit.startprob_, [1, 0, 0])
    erg = HSMM(3, topology="ergodic", max_duration=60, max_iter=15, tol=0.0).fit(seqs)
    assert np.all(np.diag(erg.transmat_) == 0.0)
    ll = np.array(erg.log_likelihood_history_)
    assert np.all(np.diff(ll) >= -1e-9 * np.abs(ll[1:]))


def test_reference_of_generated_states():
    true = _known_hsmm()
    ref = true.reference(T=100)
    assert isinstance(ref, Reference) and ref.states is not None
    states = np.argmax(true.activation(100), axis=1)
    np.testing.assert_array_equal(ref.states, states)
    np.testing.assert_allclose(ref.mu, true.means_[states])
    np.testing.assert_allclose(ref.Q[0], np.linalg.inv(true.covariances_[0]), rtol=1e-10)
    mode = true.state_sequence(100, method="mode")
    np.testing.assert_array_equal(mode, np.repeat([0, 1, 2], [20, 40, 40]))
    s1, s2 = true.state_sequence(100, "sample", random_state=5), true.state_sequence(100, "sample", random_state=5)
    np.testing.assert_array_equal(s1, s2)
    mean, cov = true.regress(np.array([[0.0], [8.0]]), [0], [1], priors=true.activation(1)[0] + 1.0)
    assert mean.shape == (2, 1) and cov.shape == (2, 1, 1)
    # time-driven GMR with activation weights (Fig. 12): a fully active state gives its own
    # conditional, the per-query weights are used row by row
    h = np.eye(3)[[0, 2]]
    mean, _ = true.regress(np.array([[0.0], [8.0]]), [0], [1], priors=h)
    np.testing.assert_allclose(mean[:, 0], true.means_[[0, 2], 1], atol=1e-12)


def test_duration_pmf_normalized_without_nan():
    p = duration_pmf("lognormal", np.array([np.log(5.0), np.log(1e6)]), np.array([0.01, 0.01]), 30)
    np.testing.assert_allclose(p.sum(1), 1.0)
    assert np.isfinite(p).all() and p[1, -1] > 0.99
    g = duration_pmf("gaussian", np.array([10.0]), np.array([4.0]), 40)
    np.testing.assert_allclose(g @ np.arange(1, 41), 10.0, rtol=1e-6)


def test_per_state_caps_cut_each_tail_below_the_quantile():
    """duration_pmf(tail=q): per state, exactly the durations whose lower or upper tail mass
    (from the full pmf) stays below q are removed, each state at its own place."""
    mean, var = np.log([6.0, 20.0]), np.array([0.3, 0.05])
    full = duration_pmf("lognormal", mean, var, 60)
    cut = duration_pmf("lognormal", mean, var, 60, tail=1e-3)
    below = np.cumsum(full, 1) < 1e-3
    above = np.cumsum(full[:, ::-1], 1)[:, ::-1] < 1e-3
    np.testing.assert_array_equal(cut == 0, (full == 0) | below | above)
    removed = 1.0 - np.where(cut > 0, full, 0.0).sum(1)
    assert np.all(removed < 2e-3) and np.all(removed > 0)
    np.testing.assert_allclose(cut[cut > 0], (full / (1.0 - removed)[:, None])[cut > 0], rtol=1e-12)
    hi = 60 - np.argmax(cut[:, ::-1] > 0, axis=1)
    assert hi[0] != hi[1]  # each state its own cap


def test_per_state_caps_recursion_equals_enumeration():
    """The recursion with per-state truncated pmfs (different supports per state, as the
    data cap rule makes them) against brute force over every state path."""
    pi, A, _ = _random_hsmm(4)
    pmf = duration_pmf("gaussian", np.array([2.0, 4.0, 3.0]), np.array([0.6, 1.5, 0.4]), 7, tail=0.02)
    assert len({tuple(np.flatnonzero(r)) for r in pmf}) == 3
    log_b = 2.0 * np.random.default_rng(5).standard_normal((1, 8, 3))
    ref = _enumerate(log_b[0], pi, A, pmf)
    kept = log_b.copy()
    ll, gamma, trans, init, dur = segment_forward_backward(log_b, np.array([8]), pi, A, pmf)
    np.testing.assert_array_equal(log_b, kept)  # one sequence: the caller's array untouched
    np.testing.assert_allclose(ll[0], ref[0], rtol=1e-12)
    for got, want in zip((gamma[0], trans, init, dur), ref[1:]):
        np.testing.assert_allclose(got, want, atol=1e-12)


def test_cap_warning_and_bad_input():
    true = _known_hsmm()
    seqs = [true.sample(90, random_state=s)[0] for s in range(3)]
    with pytest.warns(Warning, match="beyond max_duration=34"):
        HSMM(3, max_duration=34, max_iter=3).fit(seqs)
    with pytest.raises(InputError, match="sequence 0 has zero probability.*increase max_duration"):
        HSMM(3, max_duration=12, max_iter=3).fit(seqs)
    bad = [s.copy() for s in seqs]
    bad[1][3, 0] = np.inf
    with pytest.raises(InputError, match=r"sequence 1.*sample 3, dimension 0"):
        HSMM(3).fit(bad)
    with pytest.raises(InputError, match=r"sequence 0.*shorter than the 3 states"):
        HSMM(3).fit([seqs[0][:2]])
    with pytest.raises(InputError, match="D=3.*D=2"):
        true.activation(10, observations=np.zeros((4, 3)))
    with pytest.raises(InputError, match="duration"):
        HSMM(3, duration="poisson")


def test_caller_arrays_unmodified_save_load_and_random_state(tmp_path):
    true = _known_hsmm("lognormal")
    seqs = [true.sample(90, random_state=s)[0] for s in range(3)]
    copies = [s.copy() for s in seqs]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a = HSMM(3, duration="lognormal", init="kmeans++", random_state=2, max_iter=8).fit(seqs)
        b = HSMM(3, duration="lognormal", init="kmeans++", random_state=2, max_iter=8).fit(seqs)
    np.testing.assert_array_equal(a.log_likelihood_history_, b.log_likelihood_history_)
    a.score(seqs), a.predict_proba(seqs[0]), a.activation(100, seqs[1][:20])
    for s, c in zip(seqs, copies):
        np.testing.assert_array_equal(s, c)
    a.save(tmp_path / "hsmm.npz")
    c = HSMM.load(tmp_path / "hsmm.npz")
    assert repr(c) == repr(a) and "max_duration=" in repr(c)
    np.testing.assert_allclose(c.score(seqs), a.score(seqs), rtol=1e-14)
    np.testing.assert_array_equal(c.reference(60).mu, a.reference(60).mu)
    np.testing.assert_array_equal(c.duration_pmf_, a.duration_pmf_)


def test_lasa_pipeline_path():
    import occtrl as oc

    demos = oc.data.lasa("Snake")[:5].resample(200)
    hsmm = HSMM(n_states=7, duration="lognormal", max_iter=30).fit(demos.features(order=1))
    ref = hsmm.reference(T=200)
    assert ref.mu.shape == (200, 4) and ref.Q.shape == (200, 4, 4)
    assert len(np.unique(ref.states)) == 7 and np.all(np.diff(ref.states) >= 0)
    # the step-wise reference visits the states in order and ends near the demos' end
    end = np.mean([d.x[-1] for d in demos], axis=0)
    assert np.linalg.norm(ref.mu[-1, :2] - end) < 0.1 * np.ptp(demos.stacked(), axis=0).max()


def test_far_outlier_sample_keeps_the_sequence_possible():
    # one sample far out, thousands of nats more likely under state 2 (unreachable at step
    # 5) than under states 0 and 1: their scaled likelihoods would underflow to 0 (and the
    # sequence get zero probability) without the emission floor
    true = _known_hsmm()
    X, states = true.sample(90, random_state=0)
    assert states[5] == 0
    X[5] = [200.0, -25.0]  # far out along state 2's side: states 0 and 1 underflow
    assert np.isfinite(true.score([X]))
    fit = HSMM(3, max_duration=80, max_iter=5).fit([X, true.sample(90, random_state=1)[0]])
    assert np.isfinite(fit.log_likelihood_history_).all()


def test_defaults_and_settings_are_named():
    h = HSMM(3)
    assert (h.max_iter, h.verbose, h.reg, h.duration_reg, h.max_duration) == (100, False, 1e-6, 1e-3, None)
    with pytest.raises(InputError, match=r"^duration_reg must be finite and > 0 \(squared steps or log-steps\)"):
        HSMM(3, duration_reg=0.0)
    with pytest.raises(InputError, match=r"^max_duration \(steps\) must"):
        HSMM(3, max_duration=0)


def test_segment_masks_of_the_topologies():
    K = 4
    np.testing.assert_array_equal(HSMM(K, topology="ergodic")._segment_mask(), ~np.eye(K, dtype=bool))
    np.testing.assert_array_equal(HSMM(1, topology="ergodic")._segment_mask(), [[True]])
    np.testing.assert_array_equal(HSMM(K, topology="left-right")._segment_mask(), np.eye(K, k=1, dtype=bool))
    periodic = np.eye(K, k=1, dtype=bool)
    periodic[K - 1, 0] = True
    np.testing.assert_array_equal(HSMM(K, topology="periodic")._segment_mask(), periodic)


def test_user_initial_parameters_are_masked_and_normalized():
    # a user's start and transition probabilities are restricted to the topology and
    # renormalized; user durations are taken as given; state weights start uniform
    rng = np.random.default_rng(5)
    seqs = [rng.standard_normal((40, 2)).cumsum(0) for _ in range(2)]
    A = rng.uniform(0.1, 1.0, (3, 3))
    init = dict(startprob=[0.2, 0.3, 0.5], transmat=A, duration_mean=[10.0, 12.0, 15.0], duration_var=[4.0, 5.0, 6.0])
    h = HSMM(3, topology="periodic", init=init)
    h._em_initialize(np.concatenate(seqs), [40, 40], rng)
    np.testing.assert_allclose(h.startprob_, [0.2, 0.3, 0.5], rtol=1e-15)
    mask = h._segment_mask()
    np.testing.assert_allclose(h.transmat_, (A * mask) / (A * mask).sum(1, keepdims=True), rtol=1e-15)
    np.testing.assert_array_equal(h.duration_mean_, [10.0, 12.0, 15.0])
    np.testing.assert_array_equal(h.duration_var_, [4.0, 5.0, 6.0])
    np.testing.assert_allclose(h.state_weights_, 1 / 3)
    lr = HSMM(3, init=dict(startprob=[0.2, 0.3, 0.5]))  # left-right: only state 0 may start
    lr._em_initialize(np.concatenate(seqs), [40, 40], rng)
    np.testing.assert_array_equal(lr.startprob_, [1.0, 0.0, 0.0])
    for key, bad, match in [("startprob", [np.nan, 0.5, 0.5], r"^init\['startprob'\]: non-finite"),
                            ("transmat", np.ones((2, 2)), r"^init\['transmat'\]: expected shape"),
                            ("duration_mean", [1.0, 2.0], r"^init\['duration_mean'\]: expected shape"),
                            ("duration_var", [1.0, np.inf, 2.0], r"^init\['duration_var'\]: non-finite")]:
        with pytest.raises(InputError, match=match):
            HSMM(3, init={key: bad})._em_initialize(np.concatenate(seqs), [40, 40], rng)
