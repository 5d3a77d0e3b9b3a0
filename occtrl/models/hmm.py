"""Hidden Markov model with Gaussian emissions (chapter section 3.7.2, eq. 37-42).

Functional core: :func:`forward_backward` (scaled, batched over sequences) and
:func:`viterbi`; :class:`HMM` is the thin EM (Baum-Welch) wrapper.

The scaled forward recursion ``alpha_t = (alpha_{t-1} A) * b_t`` is linear in ``alpha``: a
chain of products with ``G_t = A diag(b_t)``. Instead of ``T`` Python steps on K-vectors per
sequence, every chain (all sequences, forward and backward at once) is cut into blocks of
``L ~ sqrt(T)`` steps. (1) The products of all blocks are formed together, ``L`` steps of one
batched GEMM with the shared ``A``; (2) the blocks are chained, ``T / L`` small steps, giving
the exact normalized vector at every block start and the log-likelihood; (3) the ordinary
scaled recursion runs inside all blocks at once from those starts, ``L`` steps. Rows of the
block products are renormalized at every step with their log-scales kept apart, so nothing
under- or overflows; the result equals Rabiner's scaled recursion to rounding.

The backward pass is run as the same kind of chain on ``beta'_t = b_t * beta_t``:
``beta'_t^T = (beta'_{t+1}^T A^T) * b_t`` in reversed time, so both directions share one
loop; ``beta_t = A beta'_{t+1}`` and ``xi_t ~ alpha_t(i) a_ij beta'_{t+1}(j)`` need no
division by emission likelihoods.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..exceptions import InputError
from .gaussian import logsumexp
from .init import as_rng
from .markov_model import MarkovModel, check_horizon, check_sequences, finite_init, pad_sequences

_TINY = np.finfo(float).tiny


def _scan(v0: np.ndarray, E: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Normalized chains ``v_k = ((v_{k-1} B_c) * e_{c,k}) / ||.||_1``, k = 1..n.

    Args:
        v0: start vectors, shape (C, K), non-negative, rows summing to one.
        E: non-negative step factors ``e_{c,k}``, shape (C, n, K).
        B: row-stochastic matrices, shape (G, K, K); chain c uses ``B[c // (C // G)]``.

    Returns:
        ``(v, log_norm)``: normalized vectors (C, n, K) and
        ``log ||v_0 B diag(e_1) ... B diag(e_n)||_1`` (C,). Steps with ``e = 1`` leave the norm
        unchanged (B is row-stochastic): padding after a sequence's end costs nothing.
    """
    C, n, K = E.shape
    nG = B.shape[0]
    if n == 0:
        return np.zeros((C, 0, K)), np.zeros(C)
    L = max(1, int(np.sqrt(0.5 * n)))  # calls: ~10 L in-block steps + ~4 n / L chain steps
    nb = -(-n // L)
    # step-major layout: step j of block b of chain c is Eb[j, c, b]
    Epad = np.ones((C, nb * L, K))
    Epad[:, :n] = E
    Eb = np.ascontiguousarray(np.moveaxis(Epad.reshape(C, nb, L, K), 2, 0))  # (L, C, nb, K)
    R = C * nb // nG  # rows per matrix group
    with np.errstate(divide="ignore", invalid="ignore", under="ignore"):
        # (1) block products, rows renormalized at every step (norms kept in r)
        cur = B[:, None] * Eb[0].reshape(nG, R, 1, K)  # (G, R, K, K)
        r = np.empty((L, nG, R, K))
        for j in range(L):
            if j:
                cur = (cur.reshape(nG, R * K, K) @ B).reshape(nG, R, K, K)
                cur *= Eb[j].reshape(nG, R, 1, K)
            np.maximum(np.einsum("grij->gri", cur), _TINY, out=r[j])  # a zero row stays zero
            cur /= r[j][..., None]
        P = cur.reshape(C, nb, K, K)
        S = np.log(r).sum(0).reshape(C, nb, K)  # row log-scales of the block products
        # (2) chain the blocks: rows weighted by exp(S - max S), exact normalized vector at
        # every block start; the log-norms are summed afterwards
        Smax = S.max(-1)
        Q = np.exp(S - Smax[..., None])[..., None] * P  # (C, nb, K, K)
        starts = np.empty((nb, C, K))
        norms = np.empty((nb, C))
        v = v0[:, None, :]
        for b in range(nb):
            starts[b] = v[:, 0]
            v = v @ Q[:, b]
            np.maximum(v.sum(-1)[:, 0], _TINY, out=norms[b])
            v /= norms[b][:, None, None]
        if not (norms > _TINY).all():  # a start vector met only underflowed rows: redo in logs
            v = v0
            for b in range(nb):
                starts[b] = v
                w = np.log(v) + S[:, b]
                wmax = w.max(1)
                wmax[~np.isfinite(wmax)] = 0.0
                u = (np.exp(w - wmax[:, None])[:, None, :] @ P[:, b])[:, 0]
                sb = u.sum(1)
                norms[b] = np.exp(np.log(np.maximum(sb, _TINY)) + wmax - Smax[:, b])
                v = u / np.maximum(sb, _TINY)[:, None]
        logs = np.log(norms) + Smax.T
    # (3) the scaled recursion inside all blocks at once
    out = np.empty((L, C, nb, K))
    v = np.moveaxis(starts, 0, 1).reshape(nG, R, K)
    for j in range(L):
        v = v @ B
        v *= Eb[j].reshape(nG, R, K)
        s = np.maximum(v.sum(-1, keepdims=True), _TINY)
        v = np.divide(v, s, out=out[j].reshape(nG, R, K))
    out = np.moveaxis(out, 0, 2).reshape(C, nb * L, K)[:, :n]
    return out, logs.sum(0)


def forward_backward(
    log_b: np.ndarray, lengths: np.ndarray, startprob: np.ndarray, transmat: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Scaled forward-backward of a batch of sequences (Rabiner's alpha-beta recursion).

    Args:
        log_b: log emission likelihoods ``log p(x_t | s_t = k)``, shape (M, T_max, K), any
            value after a sequence's end.
        lengths: T_m of each sequence, shape (M,).
        startprob: initial distribution Pi (eq. 40), shape (K,).
        transmat: transition matrix A (eq. 39), shape (K, K), rows summing to one.

    Returns:
        ``(log_lik (M,), gamma (M, T_max, K), xi_sum (K, K), alpha (M, T_max, K))``: per-sequence
        log-likelihoods, state posteriors ``p(s_t | x_{1:T})`` (zero after each end),
        expected transition counts summed over sequences and time, filtered
        ``p(s_t | x_{1:t})``.
    """
    M, T, K = log_b.shape
    valid = np.arange(T)[None] < lengths[:, None]  # (M, T)
    off = np.where(valid, log_b.max(axis=2), 0.0)  # per-step scale keeps max_k b = 1
    bt = np.exp(np.where(valid[..., None], log_b - off[..., None], 0.0))  # 1 after the end
    with np.errstate(divide="ignore", invalid="ignore"):
        a0 = startprob[None] * bt[:, 0]
        s0 = a0.sum(1)
        a0 = a0 / np.where(s0 > 0, s0, 1.0)[:, None]
        bl = bt[:, -1] / bt[:, -1].sum(1, keepdims=True)  # beta'_{T-1} = b_{T-1}
        E = np.concatenate([bt[:, 1:], bt[:, -2::-1]])  # forward steps, then reversed time
        v, lf = _scan(np.concatenate([a0, bl]), E, np.stack([transmat, transmat.T]))
    alpha = np.concatenate([a0[:, None], v[:M]], axis=1)
    with np.errstate(divide="ignore"):
        log_lik = np.log(s0) + lf[:M] + off.sum(1)
    # beta'_t for t = 0..T-1, then beta'_T = 1 so that beta_{T-1} = A 1 = 1
    bprime = np.concatenate([v[M:, ::-1], bl[:, None], np.ones((M, 1, K))], axis=1)
    beta = bprime[:, 1:] @ transmat.T  # beta_t = A beta'_{t+1}
    gamma = alpha * beta
    z = gamma.sum(-1, keepdims=True)
    gamma /= np.maximum(z, _TINY)
    gamma[~valid] = 0.0
    # xi_t(i, j) ~ alpha_t(i) a_ij beta'_{t+1}(j), normalized by z_t = alpha_t . beta_t
    w = np.where(valid[:, 1:, None], alpha[:, :-1] / np.maximum(z[:, :-1], _TINY), 0.0)
    xi_sum = transmat * (w.reshape(-1, K).T @ bprime[:, 1:T].reshape(-1, K))
    # the scaled emissions exp(log b - max_k log b) underflow for states more than ~745 nats
    # below the best one; when the chain has to go through such a state (e.g. a left-right
    # model whose first sample is far from state 0) the scaled pass collapses: redo those
    # sequences exactly in the log domain
    bad = ~np.isfinite(log_lik) | ((z[..., 0] <= _TINY) & valid).any(1)
    for m in np.flatnonzero(bad):
        n = int(lengths[m])
        ll_m, g_m, xi_m, a_m = _forward_backward_log(log_b[m, :n], startprob, transmat)
        xi_sum += xi_m - transmat * (w[m, : n - 1].T @ bprime[m, 1:n])
        log_lik[m], gamma[m, :n], alpha[m, :n] = ll_m, g_m, a_m
    return log_lik, gamma, xi_sum, alpha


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
        ll, gamma, xi_sum, _ = forward_backward(log_b, padded, self.startprob_, self.transmat_)
        return float(ll.sum()), (gamma, xi_sum, padded)

    def _em_m_step(self, X: np.ndarray, lengths: list[int], stats: Any) -> None:
        gamma, xi_sum, lengths = stats
        valid = np.arange(gamma.shape[1])[None] < lengths[:, None]
        g = gamma[valid]  # (N, K) in the order of X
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
        return forward_backward(log_b, lengths, self.startprob_, self.transmat_)[0]

    def predict_proba(self, sequence: np.ndarray) -> np.ndarray:
        """State posteriors ``p(s_t | x_{1:T})`` of one sequence, shape (T, K)."""
        self._check_fitted()
        seqs = check_sequences([sequence], "HMM.predict_proba", self.n_features_)
        log_b, lengths = self._batch([len(seqs[0])], seqs[0])
        return forward_backward(log_b, lengths, self.startprob_, self.transmat_)[1][0]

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
