"""The explicit-duration (HSMM) forward and backward recursions over segments, in numpy.

These loops are the reference of the compiled kernel (:mod:`occtrl.models._hsmm_kernel`
checks every build against them) and the fallback where no C compiler exists;
:mod:`occtrl.models.segments` chooses between the two. The log-domain pass
(:func:`_segment_forward_backward_log`) redoes the sequences whose scaled backward overflows.
"""

from __future__ import annotations

import numpy as np

from .gaussian import logsumexp


def _support(pmf: np.ndarray) -> tuple[int, int]:
    """Smallest and largest duration (1-based) with non-zero probability in some state."""
    nz = np.flatnonzero(pmf.any(axis=0))
    return int(nz[0]) + 1, int(nz[-1]) + 1


def _segment_forward_numpy(
    bt: np.ndarray, startprob: np.ndarray, transmat: np.ndarray, pmf: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The numpy loop of :func:`segment_forward` (same arguments and results)."""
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
    er = np.zeros((K, M))  # a bound on the rounding error of g
    with np.errstate(divide="ignore"):
        for t in range(T):
            if t:
                F = W[:, :, t - 1]  # segments that ended at t - 1
                st = AT @ F
                # mass of the segments still going on at t: the window's per-state sums are
                # the previous filtered state, minus the segments that ended at t - 1; while
                # a state's segments end, the rounding errors of these differences add up
                # against its shrinking mass: past 1e-10 of it, the window's sum instead
                r = g - F
                er += 4.5e-16 * g
                redo = (g > 0.0) & ~(er <= 1e-10 * r)
                if redo.any():
                    kk, mm = np.nonzero(redo)
                    r[kk, mm] = W[kk, mm, t : t + hi].sum(-1)
                    er[redo] = 0.0
                q = np.maximum(r, 0.0)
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
            f = btT[t] / z
            W[:, :, t : t + hi] *= f[:, :, None]
            er *= f
    return np.ascontiguousarray(W[:, :, :T].transpose(2, 1, 0)), starts, filt, log_z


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


def _posteriors_numpy(
    seg_start: np.ndarray, seg_end: np.ndarray, cF: np.ndarray, Bs: np.ndarray, valid: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The posterior assembly of :func:`segment_forward_backward` (numpy).

    Args:
        seg_start, seg_end: p(a segment of k starts / ends at t | X), (T, M, K) (overwritten).
        cF: the forward end masses times the backward scale, ``c_t ends_{t-1}`` (T - 1, M, K).
        Bs: backward values of the segment starts (T, M, K).
        valid: (M, T) True before each sequence's end.

    Returns:
        ``(gamma (M, T, K), init (K,), C (K, K))``: state posteriors, expected first states
        and ``sum_t c_t ends_{t-1}(i) Bs_t(j)`` (times ``a_ij``: the expected transitions).
    """
    K = seg_start.shape[2]
    init = seg_start[0].sum(0)  # expected first states
    return _occupancy(seg_start, seg_end, valid), init, cF.reshape(-1, K).T @ Bs[1:].reshape(-1, K)


def _occupancy(seg_start: np.ndarray, seg_end: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """State posteriors (M, T, K) from the segment start and end posteriors (T, M, K) (both
    overwritten): the segments started by t minus those ended before t, normalized per step
    (0 where ``valid`` (M, T) is False)."""
    T, M, K = seg_start.shape
    gamma = np.cumsum(seg_start, axis=0, out=seg_start)  # segments started by t ...
    gamma[1:] -= np.cumsum(seg_end, axis=0, out=seg_end)[:-1]  # ... minus those ended before t
    np.maximum(gamma, 0.0, out=gamma)
    total = gamma.reshape(-1, K) @ np.ones(K)
    gamma *= np.where(valid.T.reshape(-1), 1.0 / np.maximum(total, np.finfo(float).tiny), 0.0).reshape(T, M, 1)
    return np.ascontiguousarray(np.swapaxes(gamma, 0, 1))


def _scales_numpy(log_z: np.ndarray, ends: np.ndarray, lengths: np.ndarray) -> tuple[np.ndarray, ...]:
    """The scales of the backward pass of :func:`segment_forward_backward` (numpy).

    The backward pass is scaled by the forward normalizers (Rabiner's choice): products of
    forward and backward quantities are then posteriors up to O(1) factors, whatever the
    spread of the likelihoods or the sharpness of the duration distributions.

    Args:
        log_z: the forward's per-step log normalizers (T, M); ends: its end masses (T, M, K).
        lengths: T_m, shape (M,).

    Returns:
        ``(log_p, ys, logc, lce, flags)``: the scaled log p(X) per sequence (M,) (-inf:
        impossible), the next step's inverse normalizer ``ys_t = 1 / z_{t+1}`` (T, M), the
        log weights of segment starts ``logc_t = log(Z_{t-1} Y_t / p)`` and of segment ends
        ``lce_t = log(Z_t Y_{t+1} / p)`` (T, M; -inf after each end), with ``Z_t`` the
        product of the normalizers up to t and ``Y_t`` that of those after t, and the flags
        of :func:`_backward_numpy` (T, M).
    """
    T, M = log_z.shape
    Lf = np.cumsum(log_z, axis=0)  # (T, M)
    last = lengths - 1
    m_idx = np.arange(M)
    with np.errstate(divide="ignore"):
        log_p = Lf[last, m_idx] + np.log(ends[last, m_idx].sum(1))  # scaled log p(X)
    ok = np.isfinite(log_p)
    log_p_safe = np.where(ok, log_p, 0.0)
    Lf_prev = np.vstack([np.zeros((1, M)), Lf[:-1]])  # Lf_{t-1}
    tgrid = np.arange(T)[:, None]
    live = (tgrid < lengths[None]) & ok[None]  # (T, M)
    logy = np.where(live, log_z, 0.0)  # (T, M); 0 after each end
    logY = np.cumsum(logy[::-1], axis=0)[::-1] - logy  # log prod_{s > t} y_s
    ys = np.ones((T, M))  # btb = bt ys: emissions scaled by the next step's normalizer
    ys[:-1] = np.exp(-logy[1:])
    logc = np.where(live, Lf_prev + logY - log_p_safe, -np.inf)
    lce = np.where(live, Lf + np.vstack([logY[1:], np.zeros((1, M))]) - log_p_safe, -np.inf)
    flags = np.where(tgrid == last[None], 1, np.where(tgrid < last[None], 2, 0)).astype(np.int32)
    return log_p, ys, logc, lce, flags


def _segment_forward_backward_log(
    lb: np.ndarray, startprob: np.ndarray, transmat: np.ndarray, pmf: np.ndarray
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The explicit-duration forward-backward of one sequence in the log domain (eq. 44).

    Slower than the scaled passes (a log-sum-exp over (duration, state) every step) but free
    of their overflow: the scaled backward values of a state that the past rules out and the
    future favours grow like exp(nats below the best state), past the doubles' range after a
    few steps hundreds of nats down; :func:`occtrl.models.segments.segment_forward_backward`
    redoes such sequences here.

    Args:
        lb: log emission likelihoods of the sequence (T, K), finite.
        startprob: Pi (K,); transmat: A (K, K) between segments; pmf: p_k(d) (K, D).

    Returns:
        ``(log_p, gamma (T, K), trans (K, K), init (K,), dur (K, D))`` as one sequence's terms
        of ``segment_forward_backward`` (all zero, ``log_p = -inf``, for an impossible one).
    """
    T, K = lb.shape
    D = pmf.shape[1]
    with np.errstate(divide="ignore"):
        lpi, lA, lp = np.log(startprob), np.log(transmat), np.log(pmf).T  # lp: (D, K)
    a_st, a_end, b_st, b_end = (np.empty((T, K)) for _ in range(4))
    E = np.empty((0, K))  # E[d - 1]: log emissions of the segment of duration d ending at t
    for t in range(T):  # forward: a segment starts at t / ends at t (with x_{0:t})
        a_st[t] = lpi if t == 0 else logsumexp(a_end[t - 1][:, None] + lA, axis=0)
        E = np.vstack([np.zeros((1, K)), E[: D - 1]]) + lb[t]
        a_end[t] = logsumexp(a_st[t - np.arange(len(E))] + lp[: len(E)] + E, axis=0)
    log_p = float(logsumexp(a_end[T - 1], axis=0))
    if not np.isfinite(log_p):
        return -np.inf, np.zeros((T, K)), np.zeros((K, K)), np.zeros(K), np.zeros((K, D))
    dur = np.zeros((D, K))
    E = np.empty((0, K))  # E[d - 1]: log emissions of the segment of duration d starting at t
    for t in range(T - 1, -1, -1):  # backward: x_{t:T} given a segment starts at t / ends at t - 1
        b_end[t] = 0.0 if t == T - 1 else logsumexp(lA + b_st[t + 1], axis=1)
        E = np.vstack([np.zeros((1, K)), E[: D - 1]]) + lb[t]
        term = lp[: len(E)] + E + b_end[t + np.arange(len(E))]
        b_st[t] = logsumexp(term, axis=0)
        dur[: len(E)] += np.exp(a_st[t] + term - log_p)  # p(segment of k from t for d steps | X)
    seg_start, seg_end = np.exp(a_st + b_st - log_p), np.exp(a_end + b_end - log_p)  # (no +inf: no NaN)
    trans = np.exp(a_end[:-1, :, None] + lA + b_st[1:, None, :] - log_p).sum(0)
    init = seg_start[0].copy()
    gamma = _occupancy(seg_start[:, None], seg_end[:, None], np.ones((1, T), dtype=bool))[0]
    return log_p, gamma, trans, init, np.ascontiguousarray(dur.T)
