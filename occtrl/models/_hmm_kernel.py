"""The scaled HMM forward-backward of :func:`occtrl.models.hmm.forward_backward` in C.

numpy runs the recursion over blocks of ``sqrt(T)`` steps (a few dozen calls per block
step, whatever K is); for the small K of movement models that is microseconds of call
overhead per step for nanoseconds of arithmetic, most of an EM iteration. Here the same
recursion is one loop per sequence, compiled and cached by :mod:`occtrl._kernel`
(:mod:`occtrl.models.hmm` loads it, self-tests it against the numpy block scan and keeps
that as the fallback). The quantities are those of the numpy code (Rabiner's scaled
recursion, the backward variable carried as ``beta'_t = b_t * beta_t`` normalized to sum
to one, ``gamma_t`` and ``xi_t`` normalized by ``z_t = alpha_t . beta_t``), computed in the
natural step order, so results agree to rounding. Values below the smallest normal double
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
   Out: ll (M,) sum_t log c_t (c_t the forward normalizers); alpha, gamma: (M, T, K),
   filtered and smoothed posteriors, zero after each end; xi: (K, K) expected transition
   counts summed over the good sequences; bad: (M,) 1 where a normalizer vanished (the
   scaled recursion underflowed: the caller redoes that sequence in the log domain).
   work: K * K + 2 K doubles. Returns the number of bad sequences. */
int occtrl_hmm_forward_backward(int M, int T, int K, const int *len, const double *bt, const double *pi,
                                const double *A, double *ll, double *alpha, double *gamma, double *xi,
                                int *bad, double *work) {
    FTZ_ON;
    double *restrict S = work, *restrict beta = work + K * K, *restrict bp = beta + K;
    int n_bad = 0;
    memset(xi, 0, sizeof(double) * K * K);
    for (int m = 0; m < M; ++m) {
        const int n = len[m];
        const double *b = bt + (long)m * T * K;
        double *al = alpha + (long)m * T * K, *ga = gamma + (long)m * T * K;
        memset(al + (long)n * K, 0, sizeof(double) * (long)(T - n) * K);
        memset(ga + (long)n * K, 0, sizeof(double) * (long)(T - n) * K);
        int ok = 1;
        /* forward: alpha_t = (alpha_{t-1} A) * b_t / c_t; log c_t summed through a running
           product (c_t <= 1), logged when it gets small: one log per ~200 nats */
        double s = 0.0, lsum = 0.0, prod = 1.0;
        for (int k = 0; k < K; ++k) { al[k] = pi[k] * b[k]; s += al[k]; }
        for (int t = 0;; ++t) {
            double *restrict ac = al + (long)t * K;
            if (!(s >= DBL_MIN)) { ok = 0; break; }
            if (s < 1e-100) lsum += log(s);
            else { prod *= s; if (prod < 1e-200) { lsum += log(prod); prod = 1.0; } }
            const double inv = 1.0 / s;
            for (int k = 0; k < K; ++k) ac[k] *= inv;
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
        /* backward: beta_{n-1} = 1; beta'_t = b_t * beta_t / sum, beta_{t-1} = A beta'_t;
           gamma_t = alpha_t * beta_t / z_t, xi_{t-1} += (alpha_{t-1} / z_{t-1}) beta'_t^T (times A
           at the end) */
        if (ok) {
            memset(S, 0, sizeof(double) * K * K);
            for (int k = 0; k < K; ++k) beta[k] = 1.0;
            double z = 0.0;
            const double *an = al + (long)(n - 1) * K;
            for (int k = 0; k < K; ++k) z += an[k];
            for (int k = 0; k < K; ++k) ga[(long)(n - 1) * K + k] = an[k] / z;
            for (int t = n - 1; t > 0; --t) {
                const double *restrict bt_ = b + (long)t * K;
                double sb = 0.0;
                for (int k = 0; k < K; ++k) { bp[k] = bt_[k] * beta[k]; sb += bp[k]; }
                if (!(sb >= DBL_MIN)) { ok = 0; break; }
                const double ib = 1.0 / sb;
                for (int k = 0; k < K; ++k) bp[k] *= ib;
                const double *restrict ap = al + (long)(t - 1) * K;
                double *restrict gp = ga + (long)(t - 1) * K;
                z = 0.0;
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
                    const double w = ap[i] * iz;
                    gp[i] = w * beta[i];
                    double *restrict Si = S + (long)i * K;
                    for (int j = 0; j < K; ++j) Si[j] += w * bp[j];
                }
            }
        }
        if (!ok) { bad[m] = 1; ++n_bad; ll[m] = -INFINITY; continue; }
        bad[m] = 0;
        ll[m] = lsum + log(prod);
        for (int q = 0; q < K * K; ++q) xi[q] += S[q];
    }
    for (int q = 0; q < K * K; ++q) xi[q] *= A[q];
    FTZ_OFF;
    return n_bad;
}
"""


def declare(lib: ctypes.CDLL) -> None:
    """Argument and result types of the kernel's symbol."""
    p, i = ctypes.c_void_p, ctypes.c_int
    lib.occtrl_hmm_forward_backward.restype = i
    lib.occtrl_hmm_forward_backward.argtypes = [i, i, i] + [p] * 10


def forward_backward_c(
    lib: ctypes.CDLL, bt: np.ndarray, lengths: np.ndarray, startprob: np.ndarray, transmat: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The scaled recursion by the C kernel.

    Args:
        bt: scaled emission likelihoods (M, T, K) (see ``hmm.scaled_emissions``).
        lengths: (M,) sequence lengths, each in [1, T].
        startprob: (K,); transmat: (K, K), rows summing to one.

    Returns:
        ``(log_c (M,), alpha (M, T, K), gamma (M, T, K), xi_sum (K, K), bad (M,) bool)``:
        ``log_c`` is the sum of the log forward normalizers (the log-likelihood without the
        emission offsets; ``-inf`` where ``bad``); ``xi_sum`` excludes the bad sequences.
    """
    M, T, K = bt.shape
    bt, pi, A = (np.ascontiguousarray(x, dtype=float) for x in (bt, startprob, transmat))
    n = np.ascontiguousarray(lengths, dtype=np.int32)
    ll, alpha, gamma, xi = np.empty(M), np.empty((M, T, K)), np.empty((M, T, K)), np.empty((K, K))
    bad = np.empty(M, dtype=np.int32)
    work = np.empty(K * K + 2 * K)
    lib.occtrl_hmm_forward_backward(M, T, K, *(a.ctypes.data for a in (n, bt, pi, A, ll, alpha, gamma, xi, bad, work)))
    return ll, alpha, gamma, xi, bad.astype(bool)
