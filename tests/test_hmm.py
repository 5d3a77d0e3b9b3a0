"""Tests of occtrl.models.hmm (hmmlearn is used only as a test reference)."""

import itertools

import numpy as np
import pytest
from hmmlearn.hmm import GaussianHMM

from occtrl.exceptions import InputError, NotFittedError
from occtrl.models import HMM, Reference
from occtrl.models.gaussian import logsumexp
from occtrl.models.hmm import forward_backward, kernel_lib

TYPES = ["full", "diag", "spherical", "tied"]


def _walks(seed=0, lengths=(60, 85, 70), D=3):
    rng = np.random.default_rng(seed)
    return [0.4 * rng.standard_normal((n, D)).cumsum(0) for n in lengths]


def _hmmlearn_from(m0, ct):
    h = GaussianHMM(
        m0.n_states, covariance_type=ct, init_params="", params="stmc", n_iter=1,
        covars_prior=0.0, tol=-np.inf, implementation="scaling",
    )
    h.startprob_ = m0.startprob_.copy()
    h.transmat_ = m0.transmat_.copy()
    h.means_ = m0.means_.copy()
    h.covars_ = m0.covariances_.copy()
    return h


@pytest.mark.parametrize("ct", TYPES)
def test_em_loglik_equals_hmmlearn_per_iteration(ct):
    seqs = _walks()
    n_iter = 8
    # reg=0 and covars_prior=0 make both M-steps the plain maximum-likelihood update
    m = HMM(4, covariance_type=ct, reg=0.0, max_iter=n_iter, tol=0.0).fit(seqs)
    m0 = HMM(4, covariance_type=ct, reg=0.0, max_iter=0).fit(seqs)
    h = _hmmlearn_from(m0, ct)
    X, lengths = np.vstack(seqs), [len(s) for s in seqs]
    peer = []
    for _ in range(n_iter):  # one EM iteration per fit: history[-1] is the log-lik before it
        h.fit(X, lengths)
        peer.append(h.monitor_.history[-1])
    np.testing.assert_allclose(m.log_likelihood_history_[:n_iter], peer, rtol=1e-8)
    np.testing.assert_allclose(m.score(seqs), h.score(X, lengths), rtol=1e-8)
    np.testing.assert_allclose(m.transmat_, h.transmat_, rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(m.means_, h.means_, rtol=1e-7, atol=1e-10)


def test_posteriors_equal_hmmlearn():
    seqs = _walks(3)
    m = HMM(3, max_iter=5).fit(seqs)
    h = _hmmlearn_from(m, "full")
    np.testing.assert_allclose(m.predict_proba(seqs[1]), h.predict_proba(seqs[1]), atol=1e-9)
    np.testing.assert_array_equal(m.decode(seqs[2])[0], h.decode(seqs[2], algorithm="viterbi")[1])


@pytest.mark.parametrize("topology", ["ergodic", "left-right", "periodic"])
def test_em_never_decreases_loglik(topology):
    seqs = _walks(1, (120, 90, 150))
    m = HMM(5, topology=topology, max_iter=30, tol=0.0).fit(seqs)
    ll = np.array(m.log_likelihood_history_)
    assert ll.shape == (31,)
    assert np.all(np.diff(ll) >= -1e-9 * np.abs(ll[1:]))
    assert ll[-1] > ll[0]


@pytest.mark.parametrize("topology", ["left-right", "periodic"])
def test_topology_zeros_stay_zero(topology):
    m = HMM(5, topology=topology, max_iter=15, tol=0.0).fit(_walks(2))
    allowed = np.eye(5, dtype=bool) | np.eye(5, k=1, dtype=bool)
    if topology == "periodic":
        allowed[4, 0] = True
    assert np.all(m.transmat_[~allowed] == 0.0)
    np.testing.assert_allclose(m.transmat_.sum(1), 1.0)
    if topology == "left-right":
        assert m.startprob_[0] == 1.0 and np.all(m.startprob_[1:] == 0.0)


def _tiny_model(seed=0, K=3, D=2):
    rng = np.random.default_rng(seed)
    pi = rng.dirichlet(np.ones(K))
    A = rng.dirichlet(np.ones(K), size=K)
    means = 2.0 * rng.standard_normal((K, D))
    cov = np.array([np.eye(D) * (0.5 + k) for k in range(K)])
    X = rng.standard_normal((6, D)) * 1.5
    init = {"means": means, "covariances": cov, "startprob": pi, "transmat": A}
    return HMM(K, init=init, max_iter=0).fit([X]), X


def _enumerate(m, X):
    """log p(x, s) for every state path (brute force)."""
    lb = m._log_emissions(X)
    paths = np.array(list(itertools.product(range(m.n_states), repeat=len(X))))
    with np.errstate(divide="ignore"):
        lp = np.log(m.startprob_)[paths[:, 0]] + lb[0, paths[:, 0]]
        for t in range(1, len(X)):
            lp += np.log(m.transmat_)[paths[:, t - 1], paths[:, t]] + lb[t, paths[:, t]]
    return paths, lp


def test_viterbi_equals_brute_force():
    m, X = _tiny_model()
    paths, lp = _enumerate(m, X)
    states, logp = m.decode(X)
    np.testing.assert_array_equal(states, paths[np.argmax(lp)])
    np.testing.assert_allclose(logp, lp.max(), rtol=1e-12)


def test_score_and_posteriors_equal_brute_force():
    m, X = _tiny_model(1)
    paths, lp = _enumerate(m, X)
    total = logsumexp(lp, axis=0)
    np.testing.assert_allclose(m.score([X]), total, rtol=1e-12)
    w = np.exp(lp - total)
    gamma = np.zeros((len(X), m.n_states))
    for t in range(len(X)):
        np.add.at(gamma[t], paths[:, t], w)
    np.testing.assert_allclose(m.predict_proba(X), gamma, atol=1e-12)


def test_block_scan_survives_extreme_likelihoods():
    # emissions that differ by e^-2000 between states, long sequences of different lengths
    rng = np.random.default_rng(4)
    K, T = 4, 400
    log_b = -2000.0 * rng.random((2, T, K))
    A = rng.dirichlet(np.ones(K), size=K)
    pi = np.full(K, 0.25)
    ll, gamma, xi, alpha = forward_backward(log_b, np.array([T, 250]), pi, A)
    # reference: plain log-domain forward, one step at a time
    for m, n in enumerate((T, 250)):
        la = np.log(pi) + log_b[m, 0]
        for t in range(1, n):
            la = logsumexp(la[:, None] + np.log(A), axis=0) + log_b[m, t]
        np.testing.assert_allclose(ll[m], logsumexp(la, axis=0), rtol=1e-12)
        np.testing.assert_allclose(alpha[m, n - 1], np.exp(la - logsumexp(la, axis=0)), atol=1e-10)
    assert np.isfinite(gamma).all() and np.allclose(gamma[1, :250].sum(1), 1.0)
    assert np.all(gamma[1, 250:] == 0.0)
    np.testing.assert_allclose(xi.sum(), (T - 1) + (250 - 1), rtol=1e-10)


def test_online_forward_step_equals_batch_filter():
    seqs = _walks(5)
    m = HMM(4, max_iter=10).fit(seqs)
    x = seqs[0]
    log_b = m._log_emissions(x)[None]
    alpha_batch = forward_backward(log_b, np.array([len(x)]), m.startprob_, m.transmat_)[3][0]
    alpha = None
    for t in range(len(x)):
        alpha = m.forward_step(alpha, x[t])
        np.testing.assert_allclose(alpha, alpha_batch[t], atol=1e-10)
    # a step without observation is the prediction alpha A
    np.testing.assert_allclose(m.forward_step(alpha, None), alpha @ m.transmat_)


def test_sample_and_refit_recovers_means():
    means = np.array([[0.0, 0.0], [6.0, 0.0], [6.0, 6.0]])
    A = np.array([[0.9, 0.1, 0.0], [0.0, 0.9, 0.1], [0.1, 0.0, 0.9]])
    init = {"means": means, "covariances": np.array([0.3 * np.eye(2)] * 3), "startprob": np.ones(3) / 3, "transmat": A}
    true = HMM(3, init=init, max_iter=0).fit([np.zeros((5, 2))])
    seqs = [true.sample(300, random_state=s)[0] for s in range(4)]
    X, states = true.sample(300, random_state=0)
    np.testing.assert_allclose(X, seqs[0])
    assert set(np.unique(states)) == {0, 1, 2}
    fit = HMM(3, init="kmeans++", random_state=0, max_iter=50).fit(seqs)
    order = np.argsort(fit.means_[:, 0] + 0.1 * fit.means_[:, 1])
    np.testing.assert_allclose(fit.means_[order], means, atol=0.15)
    np.testing.assert_allclose(fit.transmat_[np.ix_(order, order)], A, atol=0.05)


def test_reference_is_stepwise_mean_and_precision():
    m = HMM(4, topology="left-right", max_iter=10).fit(_walks(6))
    ref = m.reference(T=50)
    assert isinstance(ref, Reference)
    states = np.argmax(m.activation(50), axis=1)
    np.testing.assert_array_equal(ref.states, states)
    np.testing.assert_allclose(ref.mu, m.means_[states])
    np.testing.assert_allclose(ref.Q @ m.covariances_[states], np.broadcast_to(np.eye(3), (50, 3, 3)), atol=1e-8)
    dec = m.reference(states=m.decode(_walks(6)[0])[0])
    assert dec.mu.shape == (60, 3)
    np.testing.assert_allclose(m.activation(20).sum(1), 1.0)


def test_regress_over_states_equals_gmr_of_the_states():
    from occtrl.models import gmr

    m = HMM(4, max_iter=10).fit(_walks(7))
    xq = np.linspace(-1, 1, 7)[:, None]
    mean, cov = m.regress(xq, [0], [1, 2])
    ref_mean, ref_cov = gmr(m.state_weights_, m.means_, m.covariances_, xq, [0], [1, 2])
    np.testing.assert_allclose(mean, ref_mean)
    np.testing.assert_allclose(cov, ref_cov)
    with pytest.raises(InputError, match="out of range"):
        m.regress(xq, [0], [3])


def test_bad_input_is_named():
    seqs = _walks()
    bad = [s.copy() for s in seqs]
    bad[2][7, 1] = np.nan
    with pytest.raises(InputError, match=r"sequence 2.*sample 7, dimension 1"):
        HMM(3).fit(bad)
    with pytest.raises(InputError, match=r"sequence 1.*shorter than the 5 states"):
        HMM(5, topology="left-right").fit([seqs[0], seqs[0][:4]])
    m = HMM(3, max_iter=2).fit(seqs)
    with pytest.raises(InputError, match="D=2.*D=3"):
        m.score([seqs[0][:, :2]])
    with pytest.raises(InputError, match="has D=2 but sequence 0 has D=3"):
        HMM(3).fit([seqs[0], seqs[1][:, :2]])
    with pytest.raises(InputError, match="topology"):
        HMM(3, topology="loop")
    with pytest.raises(NotFittedError):
        HMM(3).score(seqs)


def test_caller_arrays_unmodified():
    seqs = _walks()
    copies = [s.copy() for s in seqs]
    m = HMM(3, max_iter=5).fit(seqs)
    m.score(seqs), m.predict_proba(seqs[0]), m.decode(seqs[1]), m.forward_step(None, seqs[0][0])
    for s, c in zip(seqs, copies):
        np.testing.assert_array_equal(s, c)


def test_save_load_round_trip(tmp_path):
    seqs = _walks()
    m = HMM(3, covariance_type="diag", topology="left-right", max_iter=5).fit(seqs)
    m.save(tmp_path / "hmm.npz")
    m2 = HMM.load(tmp_path / "hmm.npz")
    assert repr(m2) == repr(m) and "K=3, D=3" in repr(m2)
    np.testing.assert_allclose(m2.score(seqs), m.score(seqs), rtol=1e-14)
    np.testing.assert_array_equal(m2.transmat_, m.transmat_)
    np.testing.assert_array_equal(m2.reference(T=30).mu, m.reference(T=30).mu)


def test_same_random_state_identical():
    seqs = _walks(8)
    a = HMM(4, init="kmeans++", random_state=3, max_iter=10).fit(seqs)
    b = HMM(4, init="kmeans++", random_state=3, max_iter=10).fit(seqs)
    np.testing.assert_array_equal(a.means_, b.means_)
    np.testing.assert_array_equal(a.log_likelihood_history_, b.log_likelihood_history_)
    np.testing.assert_array_equal(a.sample(40)[0], b.sample(40)[0])


def test_left_right_start_far_from_state_zero_is_exact():
    """The first sample is 100 sigma from state 0, where a left-right chain must start: the
    scaled emissions underflow and the log-domain fallback gives the exact value."""
    rng = np.random.default_rng(0)
    x = np.r_[rng.normal(10, 0.1, (30, 1)), rng.normal(0, 0.1, (30, 1))]
    init = {"means": np.array([[0.0], [10.0]]), "covariances": np.array([0.01, 0.01]), "startprob": [1, 0], "transmat": [[0.9, 0.1], [0, 1]]}
    m = HMM(2, covariance_type="spherical", topology="left-right", init=init, max_iter=0).fit([x[::-1]])
    h = GaussianHMM(2, covariance_type="spherical", init_params="", implementation="log")
    h.startprob_, h.transmat_, h.means_, h.covars_ = m.startprob_, m.transmat_, m.means_, m.covariances_
    np.testing.assert_allclose(m.score([x, x[::-1]]), h.score(np.vstack([x, x[::-1]]), [60, 60]), rtol=1e-10)
    np.testing.assert_allclose(m.predict_proba(x), h.predict_proba(x), atol=1e-10)


def test_flushing_denormals_changes_nothing_and_is_undone(monkeypatch):
    """The numpy block scan runs with denormals flushed to zero when the compiled helper
    exists: the same numbers as without it to far below any result's resolution
    (log-likelihoods to 1e-12 relative; probabilities, which lie in [0, 1], to 1e-60
    absolute: a posterior of 1e-82 may become 0), and the caller's floating-point mode is
    restored afterwards."""
    from occtrl.models import _hsmm_kernel, hmm

    monkeypatch.setattr(hmm, "kernel_lib", lambda: None)  # the numpy scan, not the C loop

    rng = np.random.default_rng(3)
    log_b = -900.0 * rng.random((3, 200, 5))  # ratios far beyond the denormal range
    A = rng.dirichlet(np.ones(5), size=5)
    A[0, 1:] = 1e-290  # tiny transitions: their products are denormal
    A /= A.sum(1, keepdims=True)
    args = (log_b, np.array([200, 150, 90]), np.full(5, 0.2), A)
    flushed = forward_backward(*args)
    tiny = np.full(4, 1e-300) * np.full(4, 1e-10)
    assert tiny[0] > 0  # denormals are back
    monkeypatch.setattr(_hsmm_kernel, "lib", lambda: None)
    plain = forward_backward(*args)
    np.testing.assert_allclose(flushed[0], plain[0], rtol=1e-12)
    for a, b in zip(flushed[1:], plain[1:]):
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-60)


def test_the_kernel_is_built_and_used():
    assert kernel_lib() is not None  # a C compiler is here: the self-test must pass


@pytest.mark.parametrize(("K", "scale", "sink"), [(5, 1.0, False), (5, 900.0, False), (5, 0.01, True), (14, 30.0, False), (14, 0.01, True)])
def test_kernel_equals_numpy_block_scan(monkeypatch, K, scale, sink):
    """The compiled recursion against the numpy block scan (a second algorithm: block
    products and chains), on sequences of different lengths (1 included), a forbidden
    transition; at scale 900 emissions far beyond the denormal range (both vectors are
    rescaled every few steps); with a sink (every state goes to state 0 with probability
    0.9) column sums far from one; K = 14 runs the kernel's generic loop (K <= 12 are
    compiled separately)."""
    from occtrl.models import hmm

    rng = np.random.default_rng(8)
    log_b = -scale * rng.random((4, 300, K))
    A = rng.dirichlet(np.ones(K), size=K)
    A[1, 3] = 0.0
    if sink:
        A = 0.1 * A / A.sum(1, keepdims=True)
        A[:, 0] += 0.9
    A /= A.sum(1, keepdims=True)
    args = (log_b, np.array([300, 1, 170, 2]), rng.dirichlet(np.ones(K)), A)
    fast = forward_backward(*args)
    monkeypatch.setattr(hmm, "kernel_lib", lambda: None)
    ref = forward_backward(*args)
    np.testing.assert_allclose(fast[0], ref[0], rtol=1e-12, atol=1e-11)  # near-zero log-likelihoods: rounding of T steps
    valid = np.arange(300)[None] < args[1][:, None]
    np.testing.assert_allclose(fast[1], ref[1], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(fast[2], ref[2], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(fast[3][valid], ref[3][valid], rtol=1e-9, atol=1e-12)
    assert np.all(fast[1][~valid] == 0.0)


def test_kernel_falls_back_to_log_domain_like_the_scan(monkeypatch):
    """A left-right chain forced through a state 1e4 nats below the best one: the scaled
    pass collapses in both implementations and the log-domain redo gives the same numbers
    (here against the plain log-domain recursion of the test above)."""
    from occtrl.models import hmm

    rng = np.random.default_rng(2)
    T, K = 50, 3
    log_b = np.zeros((2, T, K))
    log_b[:, :, 0] = -1e4  # state 0, where the chain must start, is very unlikely
    log_b[:, 1:] += -rng.random((2, T - 1, K))
    A = np.array([[0.5, 0.5, 0.0], [0.0, 0.5, 0.5], [0.0, 0.0, 1.0]])
    args = (log_b, np.array([T, 30]), np.array([1.0, 0.0, 0.0]), A)
    fast = forward_backward(*args)
    monkeypatch.setattr(hmm, "kernel_lib", lambda: None)
    ref = forward_backward(*args)
    for a, b in zip(fast, ref):
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-12)
    with np.errstate(divide="ignore"):
        for m, n in enumerate((T, 30)):
            la = np.log(args[2]) + log_b[m, 0]
            for t in range(1, n):
                la = logsumexp(la[:, None] + np.log(A), axis=0) + log_b[m, t]
            np.testing.assert_allclose(fast[0][m], logsumexp(la, axis=0), rtol=1e-12)


def test_queries_beyond_1e150_are_named_not_minus_inf():
    # issue 15 (catalogue): HMM.score of a sequence at 1e160 returned -inf silently
    rng = np.random.default_rng(0)
    hmm = HMM(2, random_state=0, max_iter=5).fit([rng.normal(size=(30, 2))])
    with pytest.raises(InputError, match="value 1e\\+160"):
        hmm.score([np.full((5, 2), 1e160)])


@pytest.mark.parametrize("topology", ["left-right", "periodic"])
def test_topology_keeps_its_allowed_transitions(topology):
    # the superdiagonal (and the wrap-around of a periodic model) is allowed and used
    m = HMM(4, topology=topology, max_iter=10, tol=0.0).fit(_walks(3))
    assert np.all(np.diag(m.transmat_, k=1) > 0.0)
    if topology == "periodic":
        assert m.transmat_[3, 0] >= 0.0 and m._transition_mask()[3, 0]


@pytest.mark.parametrize("ct", TYPES)
def test_full_precision_factors_and_saved_state(ct, tmp_path):
    # U U' = Sigma^-1 per state whatever the covariance type; the saved state restores
    # the state weights too (the default priors of regress)
    m = HMM(3, covariance_type=ct, max_iter=5).fit(_walks(4))
    U = m._prec_chol_full()
    assert U.shape == (3, 3, 3)
    np.testing.assert_allclose(U @ np.swapaxes(U, 1, 2), np.linalg.inv(m.full_covariances_), rtol=1e-8, atol=1e-10)
    m.save(tmp_path / "m.npz")
    m2 = HMM.load(tmp_path / "m.npz")
    np.testing.assert_array_equal(m2.state_weights_, m.state_weights_)
    assert m2.state_weights_.dtype == np.float64


def test_initial_parameters_and_horizon_are_named():
    from occtrl.models.markov_model import check_horizon, finite_init

    with pytest.raises(InputError, match=r"^T \(steps\) must"):
        check_horizon(0)
    for value, match in [(np.nan, "^means_init: non-finite"), ([[1.0, np.nan]], "^means_init: non-finite"), ("a", "^means_init: cannot be read")]:
        with pytest.raises(InputError, match=match):
            finite_init(value, "means_init", np.shape(value) if not isinstance(value, str) else ())
    np.testing.assert_array_equal(finite_init([[1.0, 2.0]], "means_init", (1, 2)), [[1.0, 2.0]])
