"""Hidden Markov model with Gaussian emissions (chapter section 3.7.2, eq. 37-42).

Functional core: :func:`forward_backward` (scaled, batched over sequences) and
:func:`viterbi`; :class:`HMM` is the thin EM (Baum-Welch) wrapper.

:func:`forward_backward` runs Rabiner's scaled recursion as one compiled loop per sequence
(:mod:`occtrl.models._hmm_kernel`) when a C compiler is available. The numpy fallback,
and the second implementation the kernel is checked against, is a block scan:

The scaled forward recursion ``alpha_t = (alpha_{t-1} A) * b_t`` is linear in ``alpha``: a
chain of products with ``G_t = A diag(b_t)``; the backward one, ``beta_{t-1} = G_t beta_t``,
is the same chain read the other way. Instead of ``T`` Python steps on K-vectors per
sequence, every sequence is cut into blocks of ``L ~ sqrt(T)`` steps:

1. the products ``P_b = G_{bL+1} ... G_{(b+1)L}`` of all blocks of all sequences are formed
   together, ``L`` steps of one GEMM with the shared ``A`` (rows renormalized at every step,
   their log-scales kept apart, so nothing under- or overflows);
2. the blocks are chained, ``T / L`` small steps: ``alpha`` at block starts
   (``alpha_{(b+1)L} ~ alpha_{bL} P_b``, with the log-likelihood) and ``beta`` at block ends
   (``beta_{bL} ~ P_b beta_{(b+1)L}``), both from the same products;
3. the ordinary scaled recursions run inside all blocks at once from those exact vectors,
   ``L`` steps, forward and backward together.

The result equals Rabiner's scaled recursion to rounding. The backward pass carries
``beta'_t = b_t * beta_t`` (``beta'_{t-1} = b_{t-1} * (A beta'_t)``), so that
``beta_t = A beta'_{t+1}`` and ``xi_t ~ alpha_t(i) a_ij beta'_{t+1}(j)`` need no division by
emission likelihoods.
"""

from __future__ import annotations

import ctypes
from typing import Any

import numpy as np

from .. import _kernel
from ..exceptions import InputError
from . import _hmm_kernel
from ._hmm_kernel import forward_backward_c
from ._hsmm_kernel import flush_denormals
from .gaussian import logsumexp, max_last
from .init import as_rng
from .markov_model import MarkovModel, check_horizon, check_sequences, finite_init, pad_sequences, unpad

_TINY = np.finfo(float).tiny


def _block_products(E: np.ndarray, A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row-normalized products ``A diag(e_1) A diag(e_2) ... A diag(e_L)`` of all blocks.

    Args:
        E: scaled emissions, state-major, shape (L, K, R) (R blocks).
        A: transition matrix (K, K).

    Returns:
        ``(P, S)``: products with rows summing to one (R, K, K) and the rows' log-scales
        (R, K); a row that is exactly zero stays zero (scale ``log tiny``).
    """
    L, K, R = E.shape
    AT = np.ascontiguousarray(A.T)
    ones = np.ones(K)
    # layout (column k, row i, block r): the step is one GEMM A^T (K, K) @ (K, K R), the
    # emissions and the row normalization broadcast over whole contiguous planes, and the
    # row sums are one GEMV (numpy's reductions over a short last axis are 5x slower)
    cur = A.T[:, :, None] * E[0][:, None, :]
    r = np.empty((L, K * R))
    for j in range(L):
        if j:
            cur = (AT @ cur.reshape(K, K * R)).reshape(K, K, R)
            cur *= E[j][:, None, :]
        np.add(ones @ cur.reshape(K, K * R), _TINY, out=r[j])
        cur *= (1.0 / r[j]).reshape(1, K, R)
    return np.ascontiguousarray(cur.transpose(2, 1, 0)), np.log(r).sum(0).reshape(K, R).T


def _chains(P: np.ndarray, S: np.ndarray, a0: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact normalized ``alpha`` at every block start and ``beta`` at every block end.

    Args:
        P, S: block products and row log-scales, shapes (M, nb, K, K), (M, nb, K).
        a0: normalized ``alpha_0`` (M, K).

    Returns:
        ``(starts (nb, M, K), ends (nb, M, K), log_norm (M,))``: ``log_norm`` is
        ``log || alpha_0 P_0 ... P_{nb-1} ||_1`` (the log-likelihood up to the emission
        offsets and ``alpha_0``'s normalizer).
    """
    M, nb, K, _ = P.shape
    Smax = S.max(-1)
    Q = np.exp(S - Smax[..., None])[..., None] * P  # rows weighted by their scales
    # both chains as row vectors in one batched product per block: alpha @ Q_b forward,
    # beta^T @ Q_c^T backward (c = nb - 1 - b)
    Q2 = np.concatenate([Q, np.swapaxes(Q[:, ::-1], 2, 3)])  # (2M, nb, K, K)
    out = np.empty((nb, 2 * M, K))
    norms = np.empty((nb, 2 * M))
    v = np.concatenate([a0, np.full((M, K), 1.0 / K)])[:, None, :]  # beta after the last step: 1
    for b in range(nb):
        out[b] = v[:, 0]
        v = v @ Q2[:, b]
        np.maximum(v.sum(-1)[:, 0], _TINY, out=norms[b])
        v /= norms[b][:, None, None]
    logs = (np.log(norms[:, :M]) + Smax.T).sum(0)
    return out[:, :M], out[::-1, M:], logs


def _in_blocks(E: np.ndarray, A: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The scaled recursions inside all blocks at once, forward and backward.

    Args:
        E: scaled emissions, state-major (L, K, R) with R = M nb blocks (block r of
            sequence m at r = m nb + b).
        starts: ``alpha`` at block starts (R, K); ends: ``beta`` at block ends (R, K).

    Returns:
        normalized ``alpha`` and ``beta' = b * beta`` at the block steps, both (L, K, R)
        (step ``j`` of block ``b`` is time ``1 + b L + j``).
    """
    L, K, R = E.shape
    ones = np.ones(K)
    AA = np.stack([A.T, A])  # columns: alpha' = A^T alpha, beta' = A beta'
    E2 = np.stack([E, E[::-1]], axis=1)  # step j: e_j forward, e_{L-1-j} backward
    out = np.empty((L, 2, K, R))
    v = np.empty((2, K, R))
    v[0] = A.T @ starts.T
    v[1] = ends.T  # beta'_{(b+1)L} = b * beta
    for j in range(L):
        if j:
            v = AA @ v
        v *= E2[j]
        s = ones @ v  # (2, R)
        v = np.multiply(v, (1.0 / np.maximum(s, _TINY))[:, None, :], out=out[j])
    return out[:, 0], out[::-1, 1]


def scaled_emissions(log_b: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``b_t = exp(log b_t - max_k log b_t)`` (1 after a sequence's end) and the offsets.

    Likelihoods more than 700 nats below the best state's are exactly 0 (the exponential
    of such arguments takes numpy's slow path and would end in denormals).
    """
    off = max_last(log_b)
    d = log_b - off[..., None]
    if not valid.all():
        off[~valid] = 0.0
        d[~valid] = 0.0
    far = d < -700.0
    np.maximum(d, -700.0, out=d)
    bt = np.exp(d, out=d)
    bt[far] = 0.0
    return bt, off


def forward_backward(
    log_b: np.ndarray, lengths: np.ndarray, startprob: np.ndarray, transmat: np.ndarray, *, filtered: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    """Scaled forward-backward of a batch of sequences (Rabiner's alpha-beta recursion).

    Runs in the compiled kernel (:mod:`occtrl.models._hmm_kernel`) when it is available,
    else as the numpy block scan of this module's docstring; both give the same numbers to
    rounding.

    Args:
        log_b: log emission likelihoods ``log p(x_t | s_t = k)``, shape (M, T_max, K), any
            value after a sequence's end.
        lengths: T_m of each sequence, shape (M,).
        startprob: initial distribution Pi (eq. 40), shape (K,).
        transmat: transition matrix A (eq. 39), shape (K, K), rows summing to one.
        filtered: also return the filtered posteriors (False: ``alpha`` is None, which
            saves a buffer, e.g. in EM).

    Returns:
        ``(log_lik (M,), gamma (M, T_max, K), xi_sum (K, K), alpha (M, T_max, K))``: per-sequence
        log-likelihoods, state posteriors ``p(s_t | x_{1:T})`` (zero after each end),
        expected transition counts summed over sequences and time, filtered
        ``p(s_t | x_{1:t})``.
    """
    A = np.asarray(transmat, dtype=float)
    lengths = np.asarray(lengths)
    lib = kernel_lib()
    if lib is not None:
        valid = np.arange(log_b.shape[1])[None] < lengths[:, None]
        bt, off = scaled_emissions(log_b, valid)
        log_c, alpha, gamma, xi_sum, bad = forward_backward_c(lib, bt, lengths, startprob, A, filtered)
        log_lik = log_c + off.sum(1)
    else:
        with flush_denormals():  # see occtrl.models._hsmm_kernel.flush_denormals
            log_lik, gamma, xi_sum, alpha, bad = _forward_backward(log_b, lengths, startprob, A)
    # the scaled emissions underflow for states more than 700 nats below the best one;
    # when the chain has to go through such a state (e.g. a left-right model whose first
    # sample is far from state 0) the scaled pass collapses: redo those sequences exactly
    # in the log domain
    for m in np.flatnonzero(bad):
        k = int(lengths[m])
        ll_m, g_m, xi_m, a_m = _forward_backward_log(log_b[m, :k], startprob, A)
        xi_sum += xi_m
        log_lik[m], gamma[m, :k] = ll_m, g_m
        if filtered:
            alpha[m, :k] = a_m
    return log_lik, gamma, xi_sum, (alpha if filtered else None)


def _self_test(lib: ctypes.CDLL) -> bool:
    """The kernel against the numpy block scan on small batches (different lengths, a
    forbidden transition, emissions hundreds of nats apart; K = 4 takes a compiled-K path,
    K = 13 the generic loop): a wrong or stale build fails."""
    rng = np.random.default_rng(11)
    close = lambda a, b: np.allclose(a, b, rtol=1e-10, atol=1e-13)  # noqa: E731
    for M, T, K in ((3, 23, 4), (2, 9, 13)):
        log_b = -300.0 * rng.random((M, T, K))
        lengths = np.array([T, 7, 1][:M])
        A = rng.dirichlet(np.ones(K), size=K)
        A[0, 2] = 0.0
        A /= A.sum(1, keepdims=True)
        pi = rng.dirichlet(np.ones(K))
        valid = np.arange(T)[None] < lengths[:, None]
        bt, off = scaled_emissions(log_b, valid)
        log_c, alpha, gamma, xi, bad = forward_backward_c(lib, bt, lengths, pi, A)
        ll, g_ref, xi_ref, a_ref, bad_ref = _forward_backward(log_b, lengths, pi, A)
        same = close(log_c + off.sum(1), ll) and close(gamma, g_ref) and close(xi, xi_ref) and close(alpha[valid], a_ref[valid])
        if not same or bad.any() or bad_ref.any():
            return False
    return True


def kernel_lib() -> ctypes.CDLL | None:
    """The compiled forward-backward, or None (numpy then runs; see :mod:`occtrl._kernel`)."""
    return _kernel.load("hmm", _hmm_kernel.C_SOURCE, _hmm_kernel.declare, _self_test)


def _forward_backward(
    log_b: np.ndarray, lengths: np.ndarray, startprob: np.ndarray, A: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The numpy block scan (module docstring): ``forward_backward``'s results and the
    (M,) mask of sequences whose scaled pass collapsed (left for the log domain)."""
    M, T, K = log_b.shape
    valid = np.arange(T)[None] < lengths[:, None]  # (M, T)
    bt, off = scaled_emissions(log_b, valid)
    n = T - 1
    L = max(1, int(np.sqrt(n)))  # calls: ~9 L in-block steps + ~8 n / L chain steps
    nb = max(1, -(-n // L))
    with np.errstate(divide="ignore", invalid="ignore", under="ignore"):
        a0 = startprob[None] * bt[:, 0]
        s0 = a0.sum(1)
        a0 = a0 / np.where(s0 > 0, s0, 1.0)[:, None]
        # steps t = 1..T-1 in blocks; padding (e = 1) keeps norms (A is row-stochastic);
        # layout (step j, state k, block r = m nb + b)
        E = np.ones((M, nb * L, K))
        E[:, :n] = bt[:, 1:]
        E = np.ascontiguousarray(E.reshape(M * nb, L, K).transpose(1, 2, 0))  # (L, K, R)
        P, S = _block_products(E, A)
        starts, ends, log_norm = _chains(P.reshape(M, nb, K, K), S.reshape(M, nb, K), a0)
        a_in, bp_in = _in_blocks(E, A, np.moveaxis(starts, 0, 1).reshape(M * nb, K), np.moveaxis(ends, 0, 1).reshape(M * nb, K))
        log_lik = np.log(s0) + log_norm + off.sum(1)
    # back to (M, T, K): (L, K, M, nb) -> (M, nb, L, K)
    a_in = a_in.reshape(L, K, M, nb).transpose(2, 3, 0, 1).reshape(M, nb * L, K)
    bp_in = bp_in.reshape(L, K, M, nb).transpose(2, 3, 0, 1).reshape(M, nb * L, K)
    alpha = np.concatenate([a0[:, None], a_in[:, :n]], axis=1)
    bprime = np.concatenate([bp_in[:, :n], np.ones((M, 1, K))], axis=1)  # beta'_1..beta'_{T-1}, beta'_T = 1
    beta = bprime @ A.T  # beta_t = A beta'_{t+1}, t = 0..T-1
    gamma = alpha * beta
    z = (gamma.reshape(-1, K) @ np.ones(K)).reshape(M, T, 1)
    inv_z = np.where(valid[..., None], 1.0 / np.maximum(z, _TINY), 0.0)
    gamma *= inv_z  # zero after each end
    # xi_t(i, j) ~ alpha_t(i) a_ij beta'_{t+1}(j), normalized by z_t = alpha_t . beta_t
    w = alpha[:, :-1] * (inv_z[:, :-1] * valid[:, 1:, None])  # the step t -> t+1 exists where t+1 is valid
    xi_sum = A * (w.reshape(-1, K).T @ bprime[:, :n].reshape(-1, K))
    # sequences whose scaled pass collapsed (see forward_backward): their share of xi_sum
    # is taken out here, the caller redoes them in the log domain
    bad = ~np.isfinite(log_lik) | ((z[..., 0] <= _TINY) & valid).any(1)
    for m in np.flatnonzero(bad):
        k = int(lengths[m])
        xi_sum -= A * (w[m, : k - 1].T @ bprime[m, : k - 1])
    return log_lik, gamma, xi_sum, alpha, bad


def _forward_backward_log(
    log_b: np.ndarray, startprob: np.ndarray, transmat: np.ndarray
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """Log-domain forward-backward of one sequence (T, K): slow and exact, the fallback of
    :func:`forward_backward`. Returns ``(log_lik, gamma, xi_sum, filtered alpha)``."""
    T, K = log_b.shape
    with np.errstate(divide="ignore"):
        lA, lpi = np.log(transmat), np.log(startprob)
    la = np.empty((T, K))
    lb = np.zeros((T, K))
    la[0] = lpi + log_b[0]
    for t in range(1, T):
        la[t] = logsumexp(la[t - 1][:, None] + lA, axis=0) + log_b[t]
    for t in range(T - 2, -1, -1):
        lb[t] = logsumexp(lA + (log_b[t + 1] + lb[t + 1])[None], axis=1)
    ll = float(logsumexp(la[-1], axis=0))
    gamma = np.exp(la + lb - ll)
    lxi = la[:-1, :, None] + lA[None] + (log_b[1:] + lb[1:])[:, None, :] - ll
    xi = np.exp(logsumexp(lxi, axis=0)) if T > 1 else np.zeros((K, K))
    alpha = np.exp(la - logsumexp(la, axis=1)[:, None])
    return ll, gamma, xi, alpha


def viterbi(log_b: np.ndarray, log_startprob: np.ndarray, log_transmat: np.ndarray) -> tuple[np.ndarray, float]:
    """Most likely state sequence of one sequence (log-domain Viterbi).

    Args:
        log_b: log emission likelihoods, shape (T, K).
        log_startprob: shape (K,); log_transmat: shape (K, K) (``-inf`` where forbidden).

    Returns:
        ``(states (T,), log p(x, s*))``.
    """
    T, K = log_b.shape
    back = np.empty((T, K), dtype=np.intp)
    delta = log_startprob + log_b[0]
    for t in range(1, T):
        cand = delta[:, None] + log_transmat
        back[t] = np.argmax(cand, axis=0)
        delta = cand[back[t], np.arange(K)] + log_b[t]
    states = np.empty(T, dtype=int)
    states[-1] = int(np.argmax(delta))
    for t in range(T - 1, 0, -1):
        states[t - 1] = back[t, states[t]]
    return states, float(delta[states[-1]])


class HMM(MarkovModel):
    """Hidden Markov model with one Gaussian per state, trained by Baum-Welch EM (eq. 42).

    Args:
        n_states: K.
        covariance_type: "full", "diag", "spherical" or "tied" (Fig. 5).
        topology: "ergodic" (any transition), "left-right" (i -> i, i + 1; starts in state 0)
            or "periodic" (left-right plus K-1 -> 0). Forbidden transitions stay exactly zero
            through EM.
        reg: added to the diagonal of every covariance, in squared units of the data.
        init: "kbins" (each sequence cut into K equal segments), "kmeans++", or a dict with
            "means" (K, D) and optionally "covariances" (native shape), "startprob" (K,),
            "transmat" (K, K).
        max_iter, tol: EM stopping, the rule of :mod:`occtrl.models.em` (at most
            ``max_iter`` M-steps; stop when the log-likelihood changes by at most ``tol``
            relative to it; 0 disables).
        random_state: seed of k-means++ and of :meth:`sample`.
        verbose: show an EM progress bar.
    """

    # ------------------------------------------------------------------ EM
    def fit(self, sequences: Any) -> HMM:
        """Baum-Welch EM on a list of sequences of shape (T_m, D) (different T_m allowed).

        Raises:
            InputError: non-finite values (naming sequence, sample and dimension),
                different D, or (left-right) a sequence shorter than K.
        """
        self._fit(sequences)
        return self

    def _em_initialize(self, X: np.ndarray, lengths: list[int], rng: np.random.Generator) -> None:
        K = self.n_states
        self._init_emissions(X, lengths, rng)
        mask = self._transition_mask()
        smask = self._start_mask()
        user = self.init if isinstance(self.init, dict) else {}
        if "startprob" in user:
            pi = finite_init(user["startprob"], "init['startprob']", (K,))
        else:
            pi = smask / smask.sum()
        if "transmat" in user:
            A = finite_init(user["transmat"], "init['transmat']", (K, K))
        else:
            # expected stay of T/K steps per state (a k-bins segment), the rest spread
            stay = 1.0 - min(0.5, K / np.mean(lengths))
            off = mask & ~np.eye(K, dtype=bool)
            n_off = off.sum(1, keepdims=True)
            A = np.where(off, (1.0 - stay) / np.maximum(n_off, 1), 0.0)
            A[np.diag_indices(K)] = np.where(n_off[:, 0] > 0, stay, 1.0)
        if (pi < 0).any() or (A < 0).any():
            raise InputError("init: startprob and transmat must be non-negative")
        pi = pi * smask
        A = A * mask
        if pi.sum() <= 0 or (A.sum(1) <= 0).any():
            raise InputError(f"init: startprob/transmat leave no allowed transition for the {self.topology} topology")
        self.startprob_ = pi / pi.sum()
        self.transmat_ = A / A.sum(1, keepdims=True)
        self.state_weights_ = np.full(K, 1.0 / K)

    def _batch(self, lengths: list[int], X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return pad_sequences(lengths, self._log_emissions(X))

    def _em_e_step(self, X: np.ndarray, lengths: list[int]) -> tuple[float, Any]:
        log_b, padded = self._batch(lengths, X)
        ll, gamma, xi_sum, _ = forward_backward(log_b, padded, self.startprob_, self.transmat_, filtered=False)
        return float(ll.sum()), (gamma, xi_sum, padded)

    def _em_m_step(self, X: np.ndarray, lengths: list[int], stats: Any) -> None:
        gamma, xi_sum, lengths = stats
        g = unpad(gamma, lengths)  # (N, K) in the order of X
        pi = gamma[:, 0].sum(0) * self._start_mask()
        if pi.sum() > 0:
            self.startprob_ = pi / pi.sum()
        A = xi_sum * self._transition_mask()
        rows = A.sum(1)
        ok = rows > 0  # a state never left keeps its row (no NaN)
        self.transmat_[ok] = A[ok] / rows[ok, None]
        self._emission_mstep(X, g)

    # ------------------------------------------------------------------ inference
    def score(self, sequences: Any) -> float:
        """Total log-likelihood ``sum_m log p(X_m)`` of a list of sequences."""
        return float(self.score_sequences(sequences).sum())

    def score_sequences(self, sequences: Any) -> np.ndarray:
        """Log-likelihood of each sequence, shape (M,)."""
        self._check_fitted()
        seqs = check_sequences(sequences, "HMM.score", self.n_features_)
        log_b, lengths = self._batch([len(s) for s in seqs], np.vstack(seqs))
        return forward_backward(log_b, lengths, self.startprob_, self.transmat_, filtered=False)[0]

    def predict_proba(self, sequence: np.ndarray) -> np.ndarray:
        """State posteriors ``p(s_t | x_{1:T})`` of one sequence, shape (T, K)."""
        self._check_fitted()
        seqs = check_sequences([sequence], "HMM.predict_proba", self.n_features_)
        log_b, lengths = self._batch([len(seqs[0])], seqs[0])
        return forward_backward(log_b, lengths, self.startprob_, self.transmat_, filtered=False)[1][0]

    def decode(self, sequence: np.ndarray) -> tuple[np.ndarray, float]:
        """Viterbi path of one sequence: ``(states (T,), log p(x, s*))``."""
        self._check_fitted()
        x = check_sequences([sequence], "HMM.decode", self.n_features_)[0]
        with np.errstate(divide="ignore"):
            return viterbi(self._log_emissions(x), np.log(self.startprob_), np.log(self.transmat_))

    def predict(self, sequence: np.ndarray) -> np.ndarray:
        """Viterbi states of one sequence, shape (T,)."""
        return self.decode(sequence)[0]

    def forward_step(self, alpha: np.ndarray | None, x: np.ndarray | None) -> np.ndarray:
        """One step of the online forward variable ``p(s_t | x_{1:t})`` (normalized).

        Args:
            alpha: previous forward variable (K,), or None at the first step.
            x: the new observation (D,), or None to predict without observation.

        Returns:
            the new forward variable, shape (K,), summing to one.
        """
        self._check_fitted()
        prior = self.startprob_ if alpha is None else np.asarray(alpha, dtype=float) @ self.transmat_
        if x is None:
            return prior / prior.sum()
        xv = np.asarray(x, dtype=float).reshape(1, -1)
        if xv.shape[1] != self.n_features_ or not np.isfinite(xv).all():
            raise InputError(f"x: expected a finite ({self.n_features_},) observation, got {np.shape(x)}")
        with np.errstate(divide="ignore"):
            la = np.log(prior) + self._log_emissions(xv)[0]
        la -= logsumexp(la, axis=0)
        return np.exp(la)

    def activation(self, T: int) -> np.ndarray:
        """State marginals ``p(s_t)`` without observations (``Pi A^t``), shape (T, K)."""
        self._check_fitted()
        T = check_horizon(T)
        h = np.empty((T, self.n_states))
        h[0] = self.startprob_
        for t in range(1, T):
            h[t] = h[t - 1] @ self.transmat_
        return h

    def state_sequence(self, T: int, method: str = "activation", random_state: Any = None) -> np.ndarray:
        """States for a horizon of T steps without observations.

        Args:
            T: horizon.
            method: "activation" (argmax of :meth:`activation` at each step), "viterbi" (the
                most probable Markov-chain path) or "sample".
            random_state: seed for "sample" (default: the model's).
        """
        self._check_fitted()
        T = check_horizon(T)
        if method == "activation":
            return np.argmax(self.activation(T), axis=1)
        if method == "viterbi":
            with np.errstate(divide="ignore"):
                return viterbi(np.zeros((T, self.n_states)), np.log(self.startprob_), np.log(self.transmat_))[0]
        if method == "sample":
            return self.sample(T, random_state)[1]
        raise InputError(f"method must be 'activation', 'viterbi' or 'sample', got {method!r}")

    def sample(self, T: int, random_state: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Draw one sequence: ``(X (T, D), states (T,))``."""
        self._check_fitted()
        T = check_horizon(T)
        rng = as_rng(self.random_state if random_state is None else random_state)
        states = np.empty(T, dtype=int)
        cdfA = np.cumsum(self.transmat_, axis=1)
        u = rng.random(T)
        states[0] = min(int(np.searchsorted(np.cumsum(self.startprob_), u[0] * self.startprob_.sum())), self.n_states - 1)
        for t in range(1, T):
            row = cdfA[states[t - 1]]
            states[t] = min(int(np.searchsorted(row, u[t] * row[-1])), self.n_states - 1)
        return self._sample_emissions(states, rng), states
