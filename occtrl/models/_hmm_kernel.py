"""The scaled HMM forward-backward of :func:`occtrl.models.hmm.forward_backward` in C.

numpy runs the recursion over blocks of ``sqrt(T)`` steps (a few dozen calls per block
step, whatever K is); for the small K of movement models that is microseconds of call
overhead per step for nanoseconds of arithmetic, most of an EM iteration. Here the same
recursion is one loop per sequence, compiled and cached by :mod:`occtrl._kernel`
(:mod:`occtrl.models.hmm` loads it, self-tests it against the numpy block scan and keeps
that as the fallback). The quantities are those of the numpy code (Rabiner's scaled
recursion, the backward variable carried as ``beta'_t = b_t * beta_t``, ``gamma_t`` and
``xi_t`` normalized by ``z_t = alpha_t . beta_t``), computed in the natural step order, so
results agree to rounding; the vectors are rescaled lazily (see the C comment). Values below the smallest normal double
are flushed to zero inside the loop (x86), as in :mod:`occtrl.models._hsmm_kernel`.
"""

from __future__ import annotations

import ctypes

import numpy as np

C_SOURCE = r"""
#include <math.h>
#include <string.h>
#include <float.h>
#if defined(__SSE2__)
#include <xmmintrin.h>
#define FTZ_ON const unsigned csr_ = _mm_getcsr(); _mm_setcsr(csr_ | 0x8040)
#define FTZ_OFF _mm_setcsr(csr_)
#else
#define FTZ_ON
#define FTZ_OFF
#endif

/* Scaled forward-backward of M sequences padded to T steps.
   bt: (M, T, K) emission likelihoods scaled per step (max 1), any value after an end;
   len: (M,) lengths (>= 1); pi: (K,); A: (K, K) row-major, rows summing to one.
   Out: ll (M,) log p(x) without the emission offsets; gamma: (M, T, K) smoothed posteriors;
   alpha: (M, T, K) filtered posteriors, or the same buffer as gamma (then only gamma is
   returned: the backward pass overwrites alpha_t by gamma_t); both zero after each end;
   xi: (K, K) expected transition counts summed over the good sequences; bad: (M,) 1 where
   a normalizer vanished (the scaled recursion underflowed: the caller redoes that
   sequence in the log domain). work: K * K + 2 K + T doubles. Returns the number of bad
   sequences.

   The vectors are rescaled only when their sum falls below 1e-30 (a division and a log
   every few dozen steps instead of one per step, off the critical path of the recursion):
   gamma_t and xi_t are normalized by z_t = alpha_t . beta_t and do not depend on the
   scales, log p(x) is the log of the last alpha's sum plus the logs of the rescalings. */
static inline __attribute__((always_inline)) int fb(
    int M, int T, const int K, const int *len, const double *bt, const double *pi, const double *A, double *ll,
    double *alpha, double *gamma, double *xi, int *bad, double *work) {
    double *restrict S = work, *restrict beta = work + K * K, *restrict bp = beta + K, *restrict cs = bp + K;
    const int filtered = alpha != gamma;
    int n_bad = 0;
    memset(xi, 0, sizeof(double) * K * K);
    for (int m = 0; m < M; ++m) {
        const int n = len[m];
        const double *b = bt + (long)m * T * K;
        double *al = alpha + (long)m * T * K, *ga = gamma + (long)m * T * K;
        memset(ga + (long)n * K, 0, sizeof(double) * (long)(T - n) * K);
        if (filtered) memset(al + (long)n * K, 0, sizeof(double) * (long)(T - n) * K);
        int ok = 1;
        /* forward: alpha_t = (alpha_{t-1} A) * b_t (its sum cannot grow: A is row-stochastic, b <= 1) */
        double s = 0.0, lsum = 0.0;
        for (int k = 0; k < K; ++k) { al[k] = pi[k] * b[k]; s += al[k]; }
        for (int t = 0;; ++t) {
            double *restrict ac = al + (long)t * K;
            if (s < 1e-30) {
                if (!(s >= DBL_MIN)) { ok = 0; break; }
                const double inv = 1.0 / s;
                for (int k = 0; k < K; ++k) ac[k] *= inv;
                lsum += log(s);
                s = 1.0;
            }
            cs[t] = s;
            if (t + 1 == n) break;
            double *restrict an = ac + K;
            const double *restrict bn = b + (long)(t + 1) * K;
            for (int j = 0; j < K; ++j) an[j] = 0.0;
            for (int i = 0; i < K; ++i) {
                const double a = ac[i];
                const double *restrict Ai = A + (long)i * K;
                for (int j = 0; j < K; ++j) an[j] += a * Ai[j];
            }
            s = 0.0;
            for (int j = 0; j < K; ++j) { an[j] *= bn[j]; s += an[j]; }
        }
        /* backward: beta_{n-1} = 1; beta'_t = b_t * beta_t, beta_{t-1} = A beta'_t;
           gamma_t = alpha_t * beta_t / z_t, xi_{t-1} += (alpha_{t-1} / z_{t-1}) beta'_t^T (times A
           at the end) */
        if (ok) {
            ll[m] = lsum + log(s);
            memset(S, 0, sizeof(double) * K * K);
            for (int k = 0; k < K; ++k) beta[k] = 1.0;
            double *g = ga + (long)(n - 1) * K;
            const double *an = al + (long)(n - 1) * K;
            const double is = 1.0 / s;
            for (int k = 0; k < K; ++k) g[k] = an[k] * is;
            for (int t = n - 1; t > 0; --t) {
                const double *restrict bt_ = b + (long)t * K;
                double sb = 0.0;
                for (int k = 0; k < K; ++k) { bp[k] = bt_[k] * beta[k]; sb += bp[k]; }
                if (sb < 1e-30 || sb > 1e30) { /* max beta cannot grow (A row-stochastic, b <= 1): the upper bound only guards other input */
                    if (!(sb >= DBL_MIN)) { ok = 0; break; }
                    const double ib = 1.0 / sb;
                    for (int k = 0; k < K; ++k) bp[k] *= ib;
                }
                const double *ap = al + (long)(t - 1) * K;
                double *gp = ga + (long)(t - 1) * K;
                double z = 0.0;
                for (int i = 0; i < K; ++i) {
                    const double *restrict Ai = A + (long)i * K;
                    double v = 0.0;
                    for (int j = 0; j < K; ++j) v += Ai[j] * bp[j];
                    beta[i] = v;
                    z += ap[i] * v;
                }
                if (!(z > DBL_MIN)) { ok = 0; break; }
                const double iz = 1.0 / z;
                for (int i = 0; i < K; ++i) {
                    const double w = ap[i] * iz; /* read before gp[i] overwrites it (gamma = alpha) */
                    gp[i] = w * beta[i];
                    double *restrict Si = S + (long)i * K;
                    for (int j = 0; j < K; ++j) Si[j] += w * bp[j];
                }
            }
        }
        if (!ok) { bad[m] = 1; ++n_bad; ll[m] = -INFINITY; continue; }
        bad[m] = 0;
        for (int q = 0; q < K * K; ++q) xi[q] += S[q];
        if (filtered)
            for (int t = 0; t < n; ++t) {
                const double inv = 1.0 / cs[t];
                for (int k = 0; k < K; ++k) al[(long)t * K + k] *= inv;
            }
    }
    for (int q = 0; q < K * K; ++q) xi[q] *= A[q];
    return n_bad;
}

/* The loop above with K known at compile time for small K (fully unrolled inner loops,
   the vectors in registers: two to three times faster than the generic loop at K <= 12). */
#define FB_CASE(k) case k: n = fb(M, T, k, len, bt, pi, A, ll, alpha, gamma, xi, bad, work); break;
int occtrl_hmm_forward_backward(int M, int T, int K, const int *len, const double *bt, const double *pi,
                                const double *A, double *ll, double *alpha, double *gamma, double *xi,
                                int *bad, double *work) {
    FTZ_ON;
    int n;
    switch (K) {
        FB_CASE(1) FB_CASE(2) FB_CASE(3) FB_CASE(4) FB_CASE(5) FB_CASE(6) FB_CASE(7) FB_CASE(8)
        FB_CASE(9) FB_CASE(10) FB_CASE(11) FB_CASE(12)
        default: n = fb(M, T, K, len, bt, pi, A, ll, alpha, gamma, xi, bad, work);
    }
    FTZ_OFF;
    return n;
}
"""


def declare(lib: ctypes.CDLL) -> None:
    """Argument and result types of the kernel's symbol."""
    p, i = ctypes.c_void_p, ctypes.c_int
    lib.occtrl_hmm_forward_backward.restype = i
    lib.occtrl_hmm_forward_backward.argtypes = [i, i, i] + [p] * 10


def forward_backward_c(
    lib: ctypes.CDLL, bt: np.ndarray, lengths: np.ndarray, startprob: np.ndarray, transmat: np.ndarray, filtered: bool = True
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray, np.ndarray, np.ndarray]:
    """The scaled recursion by the C kernel.

    Args:
        bt: scaled emission likelihoods (M, T, K) (see ``hmm.scaled_emissions``).
        lengths: (M,) sequence lengths, each in [1, T].
        startprob: (K,); transmat: (K, K), rows summing to one.
        filtered: also return the filtered posteriors (else ``alpha`` is None and one
            (M, T, K) buffer serves both passes).

    Returns:
        ``(log_c (M,), alpha (M, T, K) or None, gamma (M, T, K), xi_sum (K, K), bad (M,) bool)``:
        ``log_c`` is the log-likelihood without the emission offsets (``-inf`` where
        ``bad``); ``xi_sum`` excludes the bad sequences.
    """
    M, T, K = bt.shape
    bt, pi, A = (np.ascontiguousarray(x, dtype=float) for x in (bt, startprob, transmat))
    n = np.ascontiguousarray(lengths, dtype=np.int32)
    ll, gamma, xi = np.empty(M), np.empty((M, T, K)), np.empty((K, K))
    alpha = np.empty((M, T, K)) if filtered else gamma
    bad = np.empty(M, dtype=np.int32)
    work = np.empty(K * K + 2 * K + T)
    lib.occtrl_hmm_forward_backward(M, T, K, *(a.ctypes.data for a in (n, bt, pi, A, ll, alpha, gamma, xi, bad, work)))
    return ll, (alpha if filtered else None), gamma, xi, bad.astype(bool)
