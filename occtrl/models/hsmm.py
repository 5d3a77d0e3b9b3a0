"""Hidden semi-Markov model: explicit state durations (chapter section 3.7.3, eq. 43-44).

The HMM's implicit geometric duration (eq. 43) is replaced by an explicit duration
distribution per state, Gaussian or lognormal, discretized on ``1..max_duration`` steps.
Training is a true explicit-duration EM: forward-backward over *segments* (state, start,
duration), after Yu & Kobayashi (2006) / Murphy (2002), not durations counted from Viterbi
paths.

Functional core: :func:`duration_pmf`, :func:`segment_forward` and
:func:`segment_forward_backward`, batched over sequences and vectorized over states and
durations; the only Python loop runs over time. The forward keeps, per sequence, a window
``W[k, e]`` over segment *end* times ``e in [t, t + D)``: the (scaled) probability that a
segment of state k covers step t and ends at e. A new segment starting at t adds
``start_t(k) p_k(e - t + 1)``; every step multiplies the window by the emissions and
renormalizes; ``W[t]`` leaves the window as the mass of segments ending at t, which feeds the
next starts through the transition matrix. The backward pass is the mirror image over
segment start times. Expected segment counts then give the transition, initial and
duration statistics; state posteriors follow from cumulative starts minus ends.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from scipy.special import ndtr, ndtri

from .._validation import check_count, check_real
from ..exceptions import DegenerateDataWarning, InputError
from . import _hsmm_kernel
from .gaussian import logsumexp, max_last
from .init import as_rng
from .markov_model import MarkovModel, check_horizon, check_sequences, finite_init, pad_sequences, unpad

DURATIONS = ("gaussian", "lognormal")
#: Scaled emission likelihoods are floored at exp(-EMISSION_FLOOR) (nats below the best state).
EMISSION_FLOOR = 600.0
#: Duration probabilities below this fraction of a state's most likely duration are set to 0.
PMF_CUTOFF = 1e-16
#: ``max_duration=None``: durations are capped at this quantile of the broadest state's
#: duration distribution, chosen again before every E-step (see :meth:`HSMM.duration_cap`).
CAP_QUANTILE = 1.0 - 1e-6
CAP_Z = float(ndtri(CAP_QUANTILE))
_TINY = np.finfo(float).tiny


def duration_pmf(kind: str, mean: np.ndarray, var: np.ndarray, max_duration: int) -> np.ndarray:
    """Discretized duration distributions ``p_k(d)``, d = 1..max_duration, shape (K, D).

    Args:
        kind: "gaussian" (``mean``, ``var`` in steps and steps^2) or "lognormal" (``mean``,
            ``var`` of ``log d``).
        mean, var: shape (K,).
        max_duration: D, the cap.

    Returns:
        rows summing to one (normalized over the cap in the log domain: no NaN even when the
        mode lies far outside ``1..D``); values below ``PMF_CUTOFF`` times a row's maximum
        are zero.
    """
    d = np.arange(1, max_duration + 1, dtype=float)
    x = d if kind == "gaussian" else np.log(d)
    logp = -0.5 * (x[None] - mean[:, None]) ** 2 / var[:, None]
    if kind == "lognormal":
        logp = logp - x[None]  # density of d, not of log d
    p = np.exp(logp - logsumexp(logp, axis=1)[:, None])
    # durations below PMF_CUTOFF of a state's most likely one are impossible: exact zeros
    # let the forward-backward windows span only the support of the pmfs
    p[p < PMF_CUTOFF * p.max(1, keepdims=True)] = 0.0
    return p / p.sum(1, keepdims=True)


def scaled_likelihoods(log_b: np.ndarray) -> np.ndarray:
    """``exp(log b - max_k log b)`` per step (..., K), floored at ``exp(-EMISSION_FLOOR)``.

    The floor keeps a sequence that must pass through a state hundreds of nats less likely
    than the best one (e.g. a left-right model whose first sample is far from state 0)
    from getting zero probability; it changes nothing otherwise.
    """
    return np.exp(np.maximum(log_b - log_b.max(axis=-1, keepdims=True), -EMISSION_FLOOR))


def _scaled_emissions(log_b: np.ndarray, lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M, T, K) log-likelihoods -> time-major emissions scaled to max 1, offsets, validity."""
    M, T, K = log_b.shape
    valid = np.arange(T)[None] < lengths[:, None]
    lb = np.ascontiguousarray(np.swapaxes(log_b, 0, 1))  # (T, M, K), a copy
    off = max_last(lb)
    lb -= off[..., None]
    np.maximum(lb, -EMISSION_FLOOR, out=lb)
    bt = np.exp(lb, out=lb)  # scaled_likelihoods, in place
    if not valid.all():
        bt[~valid.T] = 1.0
        off[~valid.T] = 0.0
    return bt, off.T, valid


def _support(pmf: np.ndarray) -> tuple[int, int]:
    """Smallest and largest duration (1-based) with non-zero probability in some state."""
    nz = np.flatnonzero(pmf.any(axis=0))
    return int(nz[0]) + 1, int(nz[-1]) + 1


def segment_forward(
    bt: np.ndarray, startprob: np.ndarray, transmat: np.ndarray, pmf: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Scaled explicit-duration forward pass, batched over M sequences.

    Runs the C kernel of :mod:`occtrl.models._hsmm_kernel` when it is available, else the
    numpy loop (the same numbers).

    Args:
        bt: emission likelihoods (any positive scale per step), time-major (T, M, K); use 1
            for unobserved steps (time-only activation, Fig. 12).
        startprob: Pi (K,); transmat: A (K, K) between segments; pmf: p_k(d) (K, D).

    Returns:
        ``(ends, starts, filtered, log_z)``: ``ends[t]`` the scaled mass of segments ending
        at t (T, M, K), ``starts[t]`` that of segments starting at t (T, M, K),
        ``filtered[t] = p(s_t | x_{0:t})`` (T, M, K) and the per-step log normalizers (T, M).
    """
    lib = _hsmm_kernel.lib()
    if lib is not None:
        return _hsmm_kernel.forward_c(lib, bt, startprob, transmat, pmf)
    return _segment_forward_numpy(bt, startprob, transmat, pmf)


def _segment_forward_numpy(
    bt: np.ndarray, startprob: np.ndarray, transmat: np.ndarray, pmf: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Scaled explicit-duration forward pass, batched over M sequences (numpy).

    Args:
        bt: emission likelihoods (any positive scale per step), time-major (T, M, K); use 1
            for unobserved steps (time-only activation, Fig. 12).
        startprob: Pi (K,); transmat: A (K, K) between segments; pmf: p_k(d) (K, D).

    Returns:
        ``(ends, starts, filtered, log_z)``: ``ends[t]`` the scaled mass of segments ending
        at t (T, M, K), ``starts[t]`` that of segments starting at t (T, M, K),
        ``filtered[t] = p(s_t | x_{0:t})`` (T, M, K) and the per-step log normalizers (T, M).
    """
    T, M, K = bt.shape
    lo, hi = _support(pmf)
    # state-major layout (K, M, time): window slices are runs of contiguous durations
    P = np.ascontiguousarray(pmf[:, lo - 1 : hi])[:, None, :]  # (K, 1, hi - lo + 1)
    btT = np.ascontiguousarray(np.swapaxes(bt, 1, 2))  # (T, K, M)
    W = np.zeros((K, M, T + hi))
    tmp = np.empty((K, M, hi - lo + 1))
    AT = np.ascontiguousarray(transmat.T)
    starts = np.empty((T, M, K))
    filt = np.empty((T, M, K))
    log_z = np.empty((T, M))
    st = np.repeat(np.asarray(startprob, dtype=float)[:, None], M, axis=1)  # (K, M)
    g = np.zeros((K, M))  # per-state mass of the window after the previous step
    with np.errstate(divide="ignore"):
        for t in range(T):
            if t:
                F = W[:, :, t - 1]  # segments that ended at t - 1
                st = AT @ F
                # mass of the segments still going on at t: the window's per-state sums are
                # the previous filtered state, minus the segments that ended at t - 1
                q = np.maximum(g - F, 0.0)
                q += st
            else:
                q = st.copy()
            starts[t] = st.T
            q *= btT[t]
            z = q.sum(0)
            z[z == 0] = 1.0
            np.log(z, out=log_z[t])
            g = q / z
            filt[t] = g.T
            np.multiply(st[:, :, None], P, out=tmp)
            W[:, :, t + lo - 1 : t + hi] += tmp
            W[:, :, t : t + hi] *= (btT[t] / z)[:, :, None]
    return np.ascontiguousarray(W[:, :, :T].transpose(2, 1, 0)), starts, filt, log_z


def segment_forward_backward(
    log_b: np.ndarray, lengths: np.ndarray, startprob: np.ndarray, transmat: np.ndarray, pmf: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Explicit-duration forward-backward (exact, with the duration cap of ``pmf``).

    The last segment of every sequence ends at its last sample.

    Args:
        log_b: log emission likelihoods, shape (M, T_max, K) (any value after an end).
        lengths: T_m, shape (M,).
        startprob: Pi (K,); transmat: A (K, K) between segments; pmf: p_k(d) (K, D).

    Returns:
        ``(log_lik (M,), gamma (M, T_max, K), trans (K, K), init (K,), dur (K, D))``: the
        log-likelihoods, state posteriors, expected transition counts, expected first
        states and expected segment counts per state and duration (all summed over
        sequences).
    """
    with _hsmm_kernel.flush_denormals():
        return _segment_forward_backward(log_b, lengths, startprob, transmat, pmf)


def _segment_forward_backward(
    log_b: np.ndarray, lengths: np.ndarray, startprob: np.ndarray, transmat: np.ndarray, pmf: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    M, T, K = log_b.shape
    bt, off, valid = _scaled_emissions(log_b, lengths)
    ends, starts, _, log_z = segment_forward(bt, startprob, transmat, pmf)
    Lf = np.cumsum(log_z, axis=0)  # (T, M)
    last = lengths - 1
    m_idx = np.arange(M)
    with np.errstate(divide="ignore"):
        log_p = Lf[last, m_idx] + np.log(ends[last, m_idx].sum(1))  # scaled log p(X)
    ok = np.isfinite(log_p)
    log_p_safe = np.where(ok, log_p, 0.0)
    Lf_prev = np.vstack([np.zeros((1, M)), Lf[:-1]])  # Lf_{t-1}
    tgrid = np.arange(T)[:, None]
    is_end = (tgrid == last[None])[..., None]  # (T, M, 1)
    before = (tgrid < last[None])[..., None]
    live = (tgrid < lengths[None]) & ok[None]  # (T, M)

    # the backward pass is scaled by the forward normalizers (Rabiner's choice): products of
    # forward and backward quantities are then posteriors up to O(1) factors, whatever the
    # spread of the likelihoods or the sharpness of the duration distributions
    logy = np.where(live, log_z, 0.0)  # (T, M); 0 after each end
    logY = np.cumsum(logy[::-1], axis=0)[::-1] - logy  # log prod_{s > t} y_s
    btb = bt.copy()
    btb[:-1] *= np.exp(-logy[1:])[..., None]
    with np.errstate(divide="ignore"):
        logc = np.where(live, Lf_prev + logY - log_p_safe, -np.inf)  # (T, M)
        lce = np.where(live, Lf + np.vstack([logY[1:], np.zeros((1, M))]) - log_p_safe, -np.inf)
    # c_t = exp(logc_t) is -log z_t - log(mass ending at the last step): it fits in a double
    # unless the model finds the end very unlikely; then the products are formed in logs
    in_range = max(logc.max(), lce.max()) < 700.0
    c, ce = (np.exp(logc), np.exp(lce)) if in_range else (None, None)
    wst = c[..., None] * starts if in_range else _log_product(logc, starts)
    flags = np.where(is_end[..., 0], 1, np.where(before[..., 0], 2, 0)).astype(np.int32)  # (T, M)
    lib = _hsmm_kernel.lib()
    if lib is not None:
        V, Bs, dur = _hsmm_kernel.backward_c(lib, btb, wst, flags, transmat, pmf)
    else:
        V, Bs, dur = _backward_numpy(btb, wst, flags, transmat, pmf)
    # p(segment starts at t in state k | X), p(segment ends at t in state k | X), and
    # p(segment of i ends at t - 1, segment of k starts at t | X) = c_t F_{t-1}(i) a_ik Bs_t(k)
    if in_range:
        seg_start, seg_end, cF = wst * Bs, ce[..., None] * ends * V, c[1:, :, None] * ends[:-1]
    else:
        seg_start, seg_end = _log_product(logc, starts, Bs), _log_product(lce, ends, V)
        cF = _log_product(logc[1:], ends[:-1])
    init = seg_start[0].sum(0)  # expected first states
    gamma = np.cumsum(seg_start, axis=0, out=seg_start)  # segments started by t ...
    gamma[1:] -= np.cumsum(seg_end, axis=0, out=seg_end)[:-1]  # ... minus those ended before t
    np.maximum(gamma, 0.0, out=gamma)
    total = gamma.reshape(-1, K) @ np.ones(K)
    gamma *= np.where(valid.T.reshape(-1), 1.0 / np.maximum(total, _TINY), 0.0).reshape(T, M, 1)
    gamma = np.ascontiguousarray(np.swapaxes(gamma, 0, 1))
    trans = transmat * (cF.reshape(-1, K).T @ Bs[1:].reshape(-1, K))
    return np.where(ok, log_p + off.sum(1), -np.inf), gamma, trans, init, dur


def _log_product(log_c: np.ndarray, *factors: np.ndarray) -> np.ndarray:
    """``exp(log_c[..., None]) * prod(factors)`` formed in logs (no overflow, no inf * 0)."""
    with np.errstate(divide="ignore"):
        return np.exp(log_c[..., None] + sum(np.log(f) for f in factors))


def _backward_numpy(
    btb: np.ndarray, wst: np.ndarray, flags: np.ndarray, transmat: np.ndarray, pmf: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The backward loop of :func:`segment_forward_backward` (numpy), batched over sequences.

    Args:
        btb: emissions scaled by the next step's forward normalizer (T, M, K).
        wst: posterior weight of a segment start at t, up to its backward value (T, M, K).
        flags: (T, M) 1 where a sequence ends at t, 2 where it goes on, 0 after its end.
        transmat: A (K, K); pmf: p_k(d) (K, D).

    Returns:
        ``(V, Bs, dur)``: backward values of "a segment ends at t" and "a segment starts at
        t" (T, M, K), and the expected segment counts per state and duration (K, D)
        (``p_k(d)`` times the summed ``wst`` weights of the windows).
    """
    T, M, K = btb.shape
    D = pmf.shape[1]
    lo, hi = _support(pmf)
    PK = np.ascontiguousarray(pmf[:, lo - 1 : hi])[:, :, None]  # (K, hi - lo + 1, 1)
    U = np.zeros((K, M, T + hi))  # state-major, as in the forward pass
    btbT = np.ascontiguousarray(np.swapaxes(btb, 1, 2))[..., None]  # (T, K, M, 1)
    wstT = np.ascontiguousarray(np.swapaxes(wst, 1, 2))[:, :, None, :]  # (T, K, 1, M)
    A = np.ascontiguousarray(transmat)
    Bs, V = np.empty((T, M, K)), np.empty((T, M, K))
    RK = np.zeros((K, 1, hi - lo + 1))
    v = np.where(flags[T - 1] == 1, 1.0, 0.0) * np.ones((K, M))
    for t in range(T - 1, -1, -1):
        V[t] = v.T
        U[:, :, t] = v
        U[:, :, t : t + hi] *= btbT[t]
        win = U[:, :, t + lo - 1 : t + hi]  # segments starting at t with a possible duration
        bs = np.matmul(win, PK)[..., 0]  # (K, M)
        Bs[t] = bs.T
        RK += np.matmul(wstT[t], win)
        if t:
            v = np.where(flags[t - 1] == 1, 1.0, np.where(flags[t - 1] == 2, A @ bs, 0.0))
    R = np.zeros((K, D))
    R[:, lo - 1 : hi] = RK[:, 0, :]
    return V, Bs, pmf * R


class HSMM(MarkovModel):
    """Hidden semi-Markov model with Gaussian emissions and explicit durations (eq. 44).

    Args:
        n_states: K.
        duration: "gaussian" or "lognormal" state durations.
        max_duration: cap D of the durations, in steps. None (default): chosen from the
            data and the fitted durations, before every E-step, as the (1 - 1e-6)-quantile
            of the broadest state's duration distribution (at most the longest sequence;
            :meth:`duration_cap`), so the cap removes at most 1e-6 of any state's mass while
            the recursion only spans durations the data make possible. The cost of an
            E-step is linear in each state's duration support.
        covariance_type: emission covariance type (Fig. 5).
        topology: "left-right" (default: segments in order, the usual model of a discrete
            movement; training sequences end in the last state, which is held when
            generating beyond its duration), "ergodic" (any other state next: no
            self-transitions, eq. 44) or "periodic" (left-right, then K-1 -> 0).
        reg: added to every emission covariance diagonal, in squared data units.
        duration_reg: added to every duration variance, in squared steps ("gaussian") or
            squared log-steps ("lognormal").
        init: "kbins", "kmeans++" or a dict with "means" and optionally "covariances",
            "startprob", "transmat", "duration_mean", "duration_var".
        max_iter, tol: EM stopping, the rule of :mod:`occtrl.models.em`.
        random_state: seed of k-means++ and of sampling.
        verbose: EM progress bar.
    """

    def __init__(
        self,
        n_states: int,
        duration: str = "gaussian",
        max_duration: int | None = None,
        covariance_type: str = "full",
        topology: str = "left-right",
        reg: float = 1e-6,
        duration_reg: float = 1e-3,
        init: str | dict[str, Any] = "kbins",
        max_iter: int = 100,
        tol: float = 1e-6,
        random_state: int | None = None,
        verbose: bool = False,
    ) -> None:
        super().__init__(n_states, covariance_type, topology, reg, init, max_iter, tol, random_state, verbose)
        if duration not in DURATIONS:
            raise InputError(f"duration must be one of {DURATIONS}, got {duration!r}")
        self.duration = duration
        self.max_duration = None if max_duration is None else check_count(max_duration, "max_duration (steps)")
        self.duration_reg = check_real(duration_reg, "duration_reg", strict=True, unit="squared steps or log-steps")

    # ------------------------------------------------------------------ persistence
    def _config(self) -> dict[str, Any]:
        cfg = super()._config()
        cfg.update(duration=self.duration, max_duration=self.max_duration, duration_reg=self.duration_reg)
        return cfg

    def _state(self) -> dict[str, np.ndarray]:
        st = super()._state()
        st.update(duration_mean=self.duration_mean_, duration_var=self.duration_var_, max_duration=np.array(self.max_duration_))
        return st

    def _set_state(self, state: dict[str, np.ndarray]) -> None:
        self.duration_mean_ = np.array(state["duration_mean"], dtype=float)
        self.duration_var_ = np.array(state["duration_var"], dtype=float)
        self.max_duration_ = int(state["max_duration"])
        super()._set_state(state)

    def _size(self) -> str:
        return f"K={self.n_states}, D={self.n_features_}, max_duration={self.max_duration_}" if self._fitted else ""

    # ------------------------------------------------------------------ structure
    def _segment_mask(self) -> np.ndarray:
        """Allowed transitions between consecutive segments."""
        K = self.n_states
        if self.topology == "ergodic":
            return ~np.eye(K, dtype=bool) if K > 1 else np.ones((1, 1), dtype=bool)
        mask = np.eye(K, k=1, dtype=bool)
        if self.topology == "periodic":
            mask[K - 1, 0] = True
        return mask  # left-right: the last state has no successor (the movement ends in it)

    def _generation_transmat(self) -> np.ndarray:
        """Transitions used without an end in sight (activation, filtering, sampling): a
        state without successor (the last of a left-right model) is held, renewing its
        segment, so the activation keeps summing to one after the movement's end."""
        A = self.transmat_.copy()
        dead = A.sum(1) == 0
        A[dead, dead] = 1.0
        return A

    @property
    def duration_pmf_(self) -> np.ndarray:
        """``p_k(d)`` for d = 1..max_duration_, shape (K, max_duration_)."""
        self._check_fitted_or_fitting()
        return duration_pmf(self.duration, self.duration_mean_, self.duration_var_, self.max_duration_)

    @property
    def expected_durations_(self) -> np.ndarray:
        """Mean duration of each state in steps (of the capped, discretized pmf), (K,)."""
        return self.duration_pmf_ @ np.arange(1, self.max_duration_ + 1)

    # ------------------------------------------------------------------ EM
    def fit(self, sequences: Any) -> HSMM:
        """Explicit-duration EM on a list of (T_m, D) sequences.

        Raises:
            InputError: non-finite values (naming sequence, sample and dimension),
                different D, or (left-right) a sequence shorter than K.
        """
        self._fit(sequences)
        self._warn_cap()
        return self

    def _warn_cap(self) -> None:
        # mass of the untruncated duration distributions beyond the cap
        cap = self.max_duration_ + 0.5 if self.duration == "gaussian" else np.log(self.max_duration_ + 0.5)
        beyond = ndtr(-(cap - self.duration_mean_) / np.sqrt(self.duration_var_))
        if (beyond > 0.01).any():
            k = int(np.argmax(beyond))
            warnings.warn(
                f"HSMM: {100 * beyond[k]:.1f}% of state {k}'s duration distribution lies beyond "
                f"max_duration={self.max_duration_}; increase it",
                DegenerateDataWarning,
                stacklevel=3,
            )

    def _em_initialize(self, X: np.ndarray, lengths: list[int], rng: np.random.Generator) -> None:
        K = self.n_states
        self._T_max = max(lengths)
        self._init_emissions(X, lengths, rng)
        user = self.init if isinstance(self.init, dict) else {}
        smask = self._start_mask()
        pi = finite_init(user["startprob"], "init['startprob']", (K,)) if "startprob" in user else smask / smask.sum()
        self.startprob_ = pi * smask / (pi * smask).sum()
        mask = self._segment_mask()
        A = finite_init(user["transmat"], "init['transmat']", (K, K)) if "transmat" in user else mask.astype(float)
        A = A * mask
        rows = A.sum(1, keepdims=True)
        self.transmat_ = A / np.where(rows > 0, rows, 1.0)
        seg = np.mean(lengths) / K  # a k-bins segment
        if self.duration == "gaussian":
            mean, var = np.full(K, seg), np.full(K, (seg / 2.0) ** 2)
        else:
            mean, var = np.full(K, np.log(seg)), np.full(K, 0.25)
        self.duration_mean_ = finite_init(user["duration_mean"], "init['duration_mean']", (K,)) if "duration_mean" in user else mean
        self.duration_var_ = finite_init(user["duration_var"], "init['duration_var']", (K,)) if "duration_var" in user else var
        self.state_weights_ = np.full(K, 1.0 / K)
        self.max_duration_ = self.max_duration or self.duration_cap(self._T_max)

    def duration_cap(self, T_max: int) -> int:
        """The data-driven cap of ``max_duration=None``: the :data:`CAP_QUANTILE` quantile
        of the broadest state's current (continuous, untruncated) duration distribution,
        rounded up, between 2 and the longest sequence ``T_max`` (no segment is longer).
        Truncating there removes at most ``1 - CAP_QUANTILE`` of any state's mass."""
        self._check_fitted_or_fitting()
        sd = np.sqrt(self.duration_var_)
        q = self.duration_mean_ + CAP_Z * sd
        top = float(np.max(q if self.duration == "gaussian" else np.exp(np.minimum(q, 700.0))))
        return int(np.clip(np.ceil(top), 2, max(2, T_max)))

    def _em_e_step(self, X: np.ndarray, lengths: list[int]) -> tuple[float, Any]:
        if self.max_duration is None:  # the cap follows the duration model (see duration_cap)
            self.max_duration_ = self.duration_cap(self._T_max)
        log_b, padded = pad_sequences(lengths, self._log_emissions(X))
        ll, gamma, trans, init, dur = segment_forward_backward(log_b, padded, self.startprob_, self.transmat_, self.duration_pmf_)
        self._check_possible(ll)
        return float(ll.sum()), (gamma, trans, init, dur, padded)

    def _check_possible(self, ll: np.ndarray) -> None:
        bad = np.flatnonzero(~np.isfinite(ll))
        if bad.size:
            raise InputError(
                f"HSMM: sequence {bad[0]} has zero probability under the model: with max_duration="
                f"{self.max_duration_} and the {self.topology} topology it cannot be cut into segments "
                "(or every segmentation is more than ~700 nats below the best partial ones: a very poor "
                "initialization); increase max_duration or change init"
            )

    def _em_m_step(self, X: np.ndarray, lengths: list[int], stats: Any) -> None:
        gamma, trans, init, dur, lengths = stats
        g = unpad(gamma, lengths)
        pi = init * self._start_mask()
        if pi.sum() > 0:
            self.startprob_ = pi / pi.sum()
        A = trans * self._segment_mask()
        rows = A.sum(1)
        ok = rows > 0
        self.transmat_[ok] = A[ok] / rows[ok, None]
        n = dur.sum(1)
        seen = n > 10 * np.finfo(float).eps  # an unvisited state keeps its duration model
        d = np.arange(1, dur.shape[1] + 1, dtype=float)
        x = d if self.duration == "gaussian" else np.log(d)
        mean = dur @ x / np.where(seen, n, 1.0)
        var = dur @ x**2 / np.where(seen, n, 1.0) - mean**2
        self.duration_mean_ = np.where(seen, mean, self.duration_mean_)
        self.duration_var_ = np.where(seen, np.maximum(var, 0.0) + self.duration_reg, self.duration_var_)
        self._emission_mstep(X, g)

    # ------------------------------------------------------------------ inference
    def _posteriors(self, sequences: Any, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        self._check_fitted()
        seqs = check_sequences(sequences, name, self.n_features_)
        log_b, lengths = pad_sequences([len(x) for x in seqs], self._log_emissions(np.vstack(seqs)))
        ll, gamma, *_ = segment_forward_backward(log_b, lengths, self.startprob_, self.transmat_, self.duration_pmf_)
        return ll, gamma, lengths

    def score(self, sequences: Any) -> float:
        """Total log-likelihood of a list of sequences (each ending with a segment end)."""
        return float(self._posteriors(sequences, "HSMM.score")[0].sum())

    def score_sequences(self, sequences: Any) -> np.ndarray:
        """Log-likelihood of each sequence, shape (M,)."""
        return self._posteriors(sequences, "HSMM.score")[0]

    def predict_proba(self, sequence: np.ndarray) -> np.ndarray:
        """State posteriors ``p(s_t | x_{1:T})`` of one complete sequence, shape (T, K)."""
        return self._posteriors([sequence], "HSMM.predict_proba")[1][0]

    def predict(self, sequence: np.ndarray) -> np.ndarray:
        """Most probable state at each step of one sequence (posterior argmax), (T,)."""
        return np.argmax(self.predict_proba(sequence), axis=1)

    def activation(self, T: int, observations: np.ndarray | None = None) -> np.ndarray:
        """Forward variable: state activation over a horizon (Fig. 12).

        Without observations, the time-only activation ``p(s_t)`` driven by the initial
        distribution, the transitions and the durations. With a partial sequence
        ``observations`` (T_o, D), T_o <= T, the first T_o rows are the online state
        estimates ``p(s_t | x_{1:t})`` and the rest their prediction without observations.

        Returns:
            shape (T, K), rows summing to one.
        """
        self._check_fitted()
        T = check_horizon(T)
        bt = np.ones((T, 1, self.n_states))
        if observations is not None:
            x = check_sequences([observations], "HSMM.activation(observations)", self.n_features_)[0]
            if len(x) > T:
                raise InputError(f"observations: {len(x)} samples for a horizon of T={T}")
            bt[: len(x), 0] = scaled_likelihoods(self._log_emissions(x))
        return segment_forward(bt, self.startprob_, self._generation_transmat(), self.duration_pmf_)[2][:, 0]

    def forward_step(self, window: np.ndarray | None, x: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """One online step of the explicit-duration forward variable.

        Args:
            window: the previous step's window (max_duration, K) (scaled mass of the
                ongoing segments by remaining duration), or None at the first step.
            x: the new observation (D,), or None to advance in time without observation.

        Returns:
            ``(window, activation)``: the new window and ``p(s_t | x_{1:t})`` (K,).
        """
        self._check_fitted()
        K = self.n_states
        pmf_t = self.duration_pmf_.T  # (D, K)
        if window is None:
            st = self.startprob_
            W = np.zeros_like(pmf_t)
        else:
            W0 = np.asarray(window, dtype=float)
            if W0.shape != pmf_t.shape:
                raise InputError(f"window: expected shape {pmf_t.shape}, got {W0.shape}")
            st = W0[0] @ self._generation_transmat()
            W = np.vstack([W0[1:], np.zeros((1, K))])
        if x is None:
            b = np.ones(K)
        else:
            xv = np.asarray(x, dtype=float).reshape(1, -1)
            if xv.shape[1] != self.n_features_ or not np.isfinite(xv).all():
                raise InputError(f"x: expected a finite ({self.n_features_},) observation, got {np.shape(x)}")
            b = scaled_likelihoods(self._log_emissions(xv)[0])
        q = (W.sum(0) + st) * b
        z = q.sum()
        z = z if z > 0 else 1.0
        W = (W + st * pmf_t) * (b / z)
        return W, q / z

    def state_sequence(self, T: int, method: str = "activation", random_state: Any = None) -> np.ndarray:
        """States for a horizon of T steps without observations.

        Args:
            T: horizon in steps.
            method: "activation" (the most likely state at each step: argmax of
                :meth:`activation`), "mode" (most likely segment chain: start in the most
                probable state, stay for the duration mode, move to the most probable next
                state) or "sample" (segments drawn from the model).
            random_state: seed for "sample" (default: the model's).
        """
        self._check_fitted()
        T = check_horizon(T)
        if method == "activation":
            return np.argmax(self.activation(T), axis=1)
        pmf = self.duration_pmf_
        if method == "mode":
            A = self._generation_transmat()
            s, out = int(np.argmax(self.startprob_)), []
            while len(out) < T:
                out.extend([s] * (int(np.argmax(pmf[s])) + 1))
                s = int(np.argmax(A[s]))
            return np.array(out[:T])
        if method == "sample":
            return self._sample_states(T, as_rng(self.random_state if random_state is None else random_state))
        raise InputError(f"method must be 'activation', 'mode' or 'sample', got {method!r}")

    def _sample_states(self, T: int, rng: np.random.Generator) -> np.ndarray:
        pmf = self.duration_pmf_
        K = self.n_states
        A = self._generation_transmat()
        s, out = rng.choice(K, p=self.startprob_), []
        while len(out) < T:
            out.extend([s] * (int(rng.choice(pmf.shape[1], p=pmf[s])) + 1))
            s = rng.choice(K, p=A[s])
        return np.array(out[:T])

    def sample(self, T: int, random_state: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Draw one sequence of T steps: ``(X (T, D), states (T,))``."""
        self._check_fitted()
        T = check_horizon(T)
        rng = as_rng(self.random_state if random_state is None else random_state)
        states = self._sample_states(T, rng)
        return self._sample_emissions(states, rng), states
