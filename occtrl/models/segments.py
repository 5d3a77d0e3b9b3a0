"""The explicit-duration forward-backward of the HSMM (chapter section 3.7.3, eq. 44).

Forward-backward over *segments* (state, start, duration), after Yu & Kobayashi (2006) /
Murphy (2002), batched over sequences and vectorized over states and durations; the only
loop runs over time (in C, :mod:`occtrl.models._hsmm_kernel`, with this module's numpy
loops as the fallback and the reference). The forward keeps, per sequence, a window
``W[k, e]`` over segment *end* times ``e in [t, t + D)``: the (scaled) probability that a
segment of state k covers step t and ends at e. A new segment starting at t adds
``start_t(k) p_k(e - t + 1)``; every step multiplies the window by the emissions and
renormalizes; ``W[t]`` leaves the window as the mass of segments ending at t, which feeds the
next starts through the transition matrix. The backward pass is the mirror image over
segment start times. Expected segment counts then give the transition, initial and
duration statistics; state posteriors follow from cumulative starts minus ends. A sequence
whose scaled backward values overflow is redone in the log domain
(:func:`occtrl.models.segment_recursions._segment_forward_backward_log`).
"""

from __future__ import annotations

import numpy as np

from . import _hsmm_kernel
from .gaussian import logsumexp, max_last
from .segment_recursions import (
    _backward_numpy,
    _posteriors_numpy,
    _scales_numpy,
    _segment_forward_backward_log,
    _segment_forward_numpy,
)

#: Scaled emission likelihoods are floored at exp(-EMISSION_FLOOR) (nats below the best state).
EMISSION_FLOOR = 600.0
#: Duration probabilities below this fraction of a state's most likely duration are set to 0.
PMF_CUTOFF = 1e-16


def duration_pmf(kind: str, mean: np.ndarray, var: np.ndarray, max_duration: int, tail: float = 0.0) -> np.ndarray:
    """Discretized duration distributions ``p_k(d)``, d = 1..max_duration, shape (K, D).

    Args:
        kind: "gaussian" (``mean``, ``var`` in steps and steps^2) or "lognormal" (``mean``,
            ``var`` of ``log d``).
        mean, var: shape (K,).
        max_duration: D, the cap.
        tail: per-state truncation (probability, < 0.5): the durations of each row's lower
            and upper tails holding less than ``tail`` of its mass are set to 0 (each state's
            own cap, removing at most ``2 tail`` of its mass; 0 keeps ``1..D``).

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
    p /= p.sum(1, keepdims=True)
    if tail > 0.0:
        # the recursions cost each state its support: cut each row's own negligible tails
        # (the entry where the cumulative mass reaches `tail` stays, so no row empties)
        p[(np.cumsum(p, axis=1) < tail) | (np.cumsum(p[:, ::-1], axis=1)[:, ::-1] < tail)] = 0.0
        p /= p.sum(1, keepdims=True)
    return p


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
    lb = np.swapaxes(log_b, 0, 1).copy()  # (T, M, K), always a copy (M = 1: already contiguous)
    off = max_last(lb)
    lb -= off[..., None]
    np.maximum(lb, -EMISSION_FLOOR, out=lb)
    bt = np.exp(lb, out=lb)  # scaled_likelihoods, in place
    if not valid.all():
        bt[~valid.T] = 1.0
        off[~valid.T] = 0.0
    return bt, off.T, valid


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


def segment_forward_backward(
    log_b: np.ndarray, lengths: np.ndarray, startprob: np.ndarray, transmat: np.ndarray, pmf: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Explicit-duration forward-backward (exact, with the duration cap of ``pmf``).

    The last segment of every sequence ends at its last sample. Scaled passes (C kernel or
    numpy); the sequences whose scaled backward overflows (a state the past rules out, on
    steps hundreds of nats below the best state) are redone in the log domain.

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
    """The scaled passes, with the sequences whose scaled backward overflowed redone in logs.

    The backward values are scaled by the forward normalizers: a state that the past rules out
    (forward mass 0) but the future favours gets backward values of exp(its nats below the best
    state) per step, past the doubles' range after two steps ~355 nats down. The overflow shows
    as inf or NaN in that sequence's backward values (the posteriors' assembly may clip them
    to 0), or in the summed statistics (then every sequence is redone)."""
    lengths = np.asarray(lengths)
    out, bad = _scaled_forward_backward(log_b, lengths, startprob, transmat, pmf)
    if not bad.any() and all(np.isfinite(x).all() for x in out[2:]):
        return out
    if not bad.any():  # only a sum is non-finite: its sequence is unknown, redo them all
        bad[:] = True
    ll, gamma = out[0].copy(), out[1].copy()
    sums = [np.zeros_like(x) for x in out[2:]]  # trans, init, dur
    if not bad.all():
        good = np.flatnonzero(~bad)
        (ll[good], gamma[good], *sums), _ = _scaled_forward_backward(log_b[good], lengths[good], startprob, transmat, pmf)
    for m in np.flatnonzero(bad):
        x = log_b[m, : lengths[m]]
        off = x.max(axis=1, keepdims=True)  # the scaled emissions of _scaled_emissions, in logs
        log_p, g, *terms = _segment_forward_backward_log(np.maximum(x - off, -EMISSION_FLOOR), startprob, transmat, pmf)
        ll[m], gamma[m, : lengths[m]], gamma[m, lengths[m] :] = log_p + off.sum(), g, 0.0
        for s, x_ in zip(sums, terms):
            s += x_
    return ll, gamma, *sums


def _scaled_forward_backward(
    log_b: np.ndarray, lengths: np.ndarray, startprob: np.ndarray, transmat: np.ndarray, pmf: np.ndarray
) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
    """The outputs of :func:`segment_forward_backward` by the scaled passes, and the
    sequences (M,) whose backward or posterior values are not finite (all False when the
    summed statistics are finite)."""
    M, T, K = log_b.shape
    bt, off, valid = _scaled_emissions(log_b, lengths)
    lib = _hsmm_kernel.lib()
    sup = None if lib is None else _hsmm_kernel.support(pmf)  # each state's durations, for both passes
    if lib is None:
        ends, starts, _, log_z = _segment_forward_numpy(bt, startprob, transmat, pmf)
    else:
        ends, starts, _, log_z = _hsmm_kernel.forward_c(lib, bt, startprob, transmat, pmf, sup)
    scales = None if lib is None else _hsmm_kernel.scales_c(lib, log_z, ends, lengths)
    if scales is not None:
        log_p, ys, c, ce, flags = scales
        in_range = True
    else:
        log_p, ys, logc, lce, flags = _scales_numpy(log_z, ends, lengths)
        # c_t = exp(logc_t) is -log z_t - log(mass ending at the last step): it fits in a double
        # unless the model finds the end very unlikely; then the products are formed in logs
        in_range = max(logc.max(), lce.max()) < 700.0
        c, ce = (np.exp(logc), np.exp(lce)) if in_range else (None, None)
    ok = np.isfinite(log_p)
    # start weights wst = cw S: c_t starts_t, or formed in logs
    cw, S = (c, starts) if in_range else (np.ones((T, M)), _log_product(logc, starts))
    if lib is not None:
        V, Bs, dur = _hsmm_kernel.backward_c(lib, bt, ys, cw, S, flags, transmat, pmf, sup)
    else:
        V, Bs, dur = _backward_numpy(bt * ys[..., None], cw[..., None] * S, flags, transmat, pmf)
    # p(segment starts at t in state k | X), p(segment ends at t in state k | X), and
    # p(segment of i ends at t - 1, segment of k starts at t | X) = c_t F_{t-1}(i) a_ik Bs_t(k)
    if in_range and lib is not None:
        gamma, init, C = _hsmm_kernel.posteriors_c(lib, lengths, starts, Bs, ends, V, c, ce)
    else:
        if in_range:
            seg_start, seg_end, cF = c[..., None] * starts * Bs, ce[..., None] * ends * V, c[1:, :, None] * ends[:-1]
        else:
            seg_start, seg_end = _log_product(logc, starts, Bs), _log_product(lce, ends, V)
            cF = _log_product(logc[1:], ends[:-1])
        gamma, init, C = _posteriors_numpy(seg_start, seg_end, cF, Bs, valid)
    trans = transmat * C
    bad = np.zeros(M, dtype=bool)
    # an inf or NaN backward value reaches the duration statistics (every window entry is
    # added to them with its start weight: inf, or NaN where that weight is 0), so the small
    # sums are checked first and the (T, M, K) arrays only when they fail
    if not all(np.isfinite(x).all() for x in (trans, init, dur)):
        bad = ~(np.isfinite(V).all(axis=(0, 2)) & np.isfinite(Bs).all(axis=(0, 2)) & np.isfinite(gamma).all(axis=(1, 2)))
    return (np.where(ok, log_p + off.sum(1), -np.inf), gamma, trans, init, dur), bad


def _log_product(log_c: np.ndarray, *factors: np.ndarray) -> np.ndarray:
    """``exp(log_c[..., None]) * prod(factors)`` formed in logs (no overflow, no inf * 0)."""
    with np.errstate(divide="ignore"):
        return np.exp(log_c[..., None] + sum(np.log(f) for f in factors))


