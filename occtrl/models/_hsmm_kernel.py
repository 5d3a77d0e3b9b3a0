"""The explicit-duration recursions of :mod:`occtrl.models.segments` in C.

The forward and backward passes over segments are sequential in time; in numpy every step
costs a dozen calls of a few microseconds on (K, M, D) windows, which is most of an HSMM
EM iteration. The same loops are written here in C (one sequence at a time, each state's
window restricted to the durations its pmf allows and to the entries that can be non-zero),
compiled and cached by :mod:`occtrl._kernel`, with the backward pass's scales and the
posterior assembly. They compute what the numpy loops compute: the backward pass, the scales
and the assembly in the same order of operations per entry (the log of each sequence's final
mass is the C library's; numpy's may differ in the last bit), the forward pass with its
windows lazily scaled (one running scale per state instead of rescaling every entry each
step: equal to rounding) and without the entries past the last step (never read). Both
forwards take a state's ongoing mass as its mass minus the mass ending, and the window's sum
instead where a bound on the accumulated rounding error of that difference passes 1e-10 of
it (nearly dead states: tests/test_segments.py checks them against an 80-bit oracle). Values
below the smallest normal double (2.2e-308) are flushed to zero (x86 only). The numpy code
stays the fallback (and the second implementation the tests and the build's self-test
compare against).
"""

from __future__ import annotations

import contextlib
import ctypes
from collections.abc import Iterator

import numpy as np

from .. import _kernel
from .segment_recursions import _backward_numpy, _posteriors_numpy, _scales_numpy, _segment_forward_numpy

_C_SOURCE = r"""
#include <string.h>
#if defined(__SSE2__)
#include <xmmintrin.h>
/* Flush denormals to zero inside the loops: masses of states hundreds of nats below the
   best one pass through the denormal range on their way to 0, where x86 arithmetic is two
   orders of magnitude slower. The caller's mode is restored on return. */
#define FTZ_ON const unsigned csr_ = _mm_getcsr(); _mm_setcsr(csr_ | 0x8040)
#define FTZ_OFF _mm_setcsr(csr_)
#else
#define FTZ_ON
#define FTZ_OFF
#endif

/* The two passes' inner loops are runs of independent multiply-adds over durations: gcc
   builds them twice, for SSE2 and for AVX2 (4 doubles a step; no FMA, so the same roundings),
   and picks one at load time. */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define WIDE __attribute__((target_clones("avx2", "default")))
#else
#define WIDE
#endif

/* Forward pass (segment_forward). bt, ends, starts, filt: (T, M, K) time-major; z_out: (T, M)
   the normalizers (the caller takes their logs); A: (K, K) row-major; pmf: (K, D); lo, hi:
   1-based support of each state's pmf.
   work: K * (T + D) + 11 K + K * (D + 1) + K * K doubles. Returns 0.
   Lazy scaling: every entry of state k's window is multiplied by the same f_k(t) = b_k(t) / z_t
   at every step, so the window is stored divided by their running product sc[k]
   (true value = stored * sc[k]); a step then only adds the new segments (c / sc) p(d), over
   the pmf's support, instead of also rescaling every ongoing segment. The product is folded
   into the stored values (the plain step: (w sc) f) whenever it would leave [1e-100, 1e100]. */
#define SC_LO 1e-100
#define SC_HI 1e100
WIDE int occtrl_hsmm_forward(int T, int M, int K, int D, const double *bt, const double *pi, const double *A,
                        const double *pmf, const int *lo, const int *hi, double *ends, double *starts,
                        double *filt, double *z_out, double *work) {
    FTZ_ON;
    const int W = T + D;
    double *Wn = work, *st = work + K * W, *g = st + K, *q = g + K, *sc = q + K, *F = sc + K;
    double *bz = F + K; /* per state: the (stored) mass of the segments ending after the last step */
    double *er = bz + K; /* per state: a bound on the rounding error of g (see the step) */
    double *tl = er + K; /* tl[k (D + 1) + e] = sum_{j >= e} p_k[j]: the pmf's mass from e on */
    int *n_lo = (int *)(tl + (long)K * (D + 1)), *n_hi = n_lo + K; /* [n_lo, n_hi): the entries that can be non-zero */
    int *nz = n_hi + K, *ix = nz + K; /* column j of A: its nz[j] non-zero rows ix[j K ...] (left-right: one) */
    for (int j = 0; j < K; ++j) {
        nz[j] = 0;
        for (int i = 0; i < K; ++i) if (A[i * K + j] != 0.0) ix[j * K + nz[j]++] = i;
    }
    for (int k = 0; k < K; ++k) {
        double s = 0.0;
        tl[(long)k * (D + 1) + D] = 0.0;
        for (int e = D - 1; e >= 0; --e) { s += pmf[(long)k * D + e]; tl[(long)k * (D + 1) + e] = s; }
    }
    for (int m = 0; m < M; ++m) {
        memset(Wn, 0, sizeof(double) * K * W);
        for (int k = 0; k < K; ++k) { st[k] = pi[k]; g[k] = 0.0; F[k] = 0.0; sc[k] = 1.0; bz[k] = 0.0; er[k] = 0.0; n_lo[k] = T; n_hi[k] = 0; }
        for (int t = 0; t < T; ++t) {
            const double *b = bt + ((long)t * M + m) * K;
            if (t) {
                for (int j = 0; j < K; ++j) {
                    double s = 0.0;
                    for (int n = 0; n < nz[j]; ++n) s += A[ix[j * K + n] * K + j] * F[ix[j * K + n]]; /* zeros skipped */
                    st[j] = s;
                }
                for (int k = 0; k < K; ++k) {
                    /* the mass of k's segments going on at t: its mass minus the one ending at
                       t - 1. While k's segments end, step after step, the rounding errors of
                       these differences add up against a shrinking mass (the error is eps times
                       the state's past mass, however small its present one); er[k] bounds that
                       error, and past 1e-10 of the difference the window's sum replaces it */
                    double r = g[k] - F[k];
                    const double ea = er[k] + 4.5e-16 * g[k];
                    if (g[k] > 0.0 && !(ea <= 1e-10 * r)) {
                        double s = bz[k];
                        for (int i = n_lo[k] > t ? n_lo[k] : t; i < n_hi[k]; ++i) s += Wn[(long)k * W + i];
                        r = s * sc[k];
                        er[k] = 0.0;
                    } else {
                        er[k] = ea;
                    }
                    q[k] = (r > 0.0 ? r : 0.0) + st[k];
                }
            } else {
                for (int k = 0; k < K; ++k) q[k] = st[k];
            }
            double z = 0.0;
            for (int k = 0; k < K; ++k) { q[k] *= b[k]; z += q[k]; }
            if (z == 0.0) z = 1.0;
            z_out[(long)t * M + m] = z; /* the caller takes the logs (numpy's vectorized log) */
            double *so = starts + ((long)t * M + m) * K, *fo = filt + ((long)t * M + m) * K;
            for (int k = 0; k < K; ++k) { so[k] = st[k]; g[k] = q[k] / z; fo[k] = g[k]; }
            for (int k = 0; k < K; ++k) {
                /* new segments of k starting at t end at t + d - 1 (d in [lo, hi]); then every
                   ongoing segment of k (ending in [t, t + hi)) takes the emission of step t.
                   Only the entries in [n_lo, n_hi) (absolute end steps) can be non-zero: the
                   range grows with the new segments and is trimmed of the exact zeros at its
                   ends after every fold (a state far below the best one underflows to 0 and
                   then costs nothing; zeros stay zeros, so the results are unchanged). */
                double *restrict w = Wn + k * W + t;
                const double *restrict p = pmf + (long)k * D;
                const double c = st[k], f = b[k] / z;
                er[k] *= f; /* the error bound follows the mass */
                /* entries past the last step (t + e >= T) are never read: not formed */
                const int l = lo[k] - 1, h = hi[k] < T - t ? hi[k] : T - t, add = c != 0.0 && l < h;
                const int beyond = c != 0.0 && h < hi[k]; /* new segments ending after the last step */
                const double tb = beyond ? tl[(long)k * (D + 1) + h] : 0.0;
                if (add) {
                    if (n_lo[k] >= n_hi[k]) { n_lo[k] = t + l; n_hi[k] = t + h; }
                    else { if (n_lo[k] > t + l) n_lo[k] = t + l; if (n_hi[k] < t + h) n_hi[k] = t + h; }
                }
                if (n_lo[k] < t) n_lo[k] = t;
                if (n_lo[k] >= n_hi[k] && bz[k] == 0.0 && !beyond) { F[k] = 0.0; sc[k] = 1.0; continue; } /* an all-zero window */
                const int e0 = n_lo[k] - t, e1 = n_hi[k] - t < h ? n_hi[k] - t : h; /* [e0, e1) relative to t */
                const double ns = sc[k] * f, a = c / sc[k];
                if (ns > SC_LO && ns < SC_HI && a < SC_HI) { /* lazy step: add the new segments */
                    if (add) for (int e = l; e < h; ++e) w[e] += a * p[e];
                    if (beyond) bz[k] += a * tb;
                    sc[k] = ns;
                } else { /* fold: the plain step on the true values, (w sc + c p) f */
                    const double s0 = sc[k];
                    if (add) {
                        for (int e = e0; e < l && e < e1; ++e) w[e] = (w[e] * s0) * f;
                        for (int e = l; e < h; ++e) w[e] = (w[e] * s0 + c * p[e]) * f;
                    } else {
                        for (int e = e0; e < e1; ++e) w[e] = (w[e] * s0) * f;
                    }
                    bz[k] = beyond ? (bz[k] * s0 + c * tb) * f : (bz[k] * s0) * f;
                    sc[k] = 1.0;
                    const double *wk = Wn + k * W;
                    while (n_lo[k] < n_hi[k] && wk[n_lo[k]] == 0.0) ++n_lo[k];
                    while (n_hi[k] > n_lo[k] && wk[n_hi[k] - 1] == 0.0) --n_hi[k];
                }
                F[k] = w[0] * sc[k];
            }
            for (int k = 0; k < K; ++k) ends[((long)t * M + m) * K + k] = F[k];
        }
    }
    FTZ_OFF;
    return 0;
}

/* Backward pass (segment_forward_backward). bt, S, V, Bs: (T, M, K); ys, cw, flags: (T, M);
   the emissions are btb = bt ys, the start weights wst = cw S (the products numpy forms);
   flags: 1 where the sequence ends at t, 2 where it goes on after t, 0 after its end;
   R: (K, D) accumulated (callers zero it). work: K * (T + D) + 4 K + K * K doubles. */
WIDE int occtrl_hsmm_backward(int T, int M, int K, int D, const double *bt, const double *ys, const double *cw,
                         const double *S, const int *flags,
                         const double *A, const double *pmf, const int *lo, const int *hi, double *V,
                         double *Bs, double *R, double *work) {
    FTZ_ON;
    const int W = T + D;
    double *U = work, *v = work + K * W, *bs = v + K;
    int *n_lo = (int *)(bs + K), *n_hi = n_lo + K; /* first and last step with a non-zero end value */
    int *nz = n_hi + K, *ix = nz + K; /* row i of A: its nz[i] non-zero columns ix[i K ...] */
    for (int i = 0; i < K; ++i) {
        nz[i] = 0;
        for (int j = 0; j < K; ++j) if (A[i * K + j] != 0.0) ix[i * K + nz[i]++] = j;
    }
    for (int m = 0; m < M; ++m) {
        memset(U, 0, sizeof(double) * K * W);
        for (int k = 0; k < K; ++k) { v[k] = flags[(long)(T - 1) * M + m] == 1 ? 1.0 : 0.0; n_lo[k] = T; n_hi[k] = -1; }
        for (int t = T - 1; t >= 0; --t) {
            const long tm = (long)t * M + m;
            for (int k = 0; k < K; ++k) {
                V[tm * K + k] = v[k];
                U[k * W + t] = v[k];
                if (v[k] != 0.0) { n_lo[k] = t; if (n_hi[k] < 0) n_hi[k] = t; }
            }
            for (int k = 0; k < K; ++k) {
                /* every window entry (a segment of k from t to e, then its end value) takes the
                   emission of step t; those with a possible duration give the segment starting
                   at t (dot with the pmf) and the duration statistics (axpy) */
                double *restrict u = U + k * W + t;
                double *restrict r = R + (long)k * D;
                const double *restrict p = pmf + (long)k * D;
                const double f = bt[tm * K + k] * ys[tm], c = cw[tm] * S[tm * K + k];
                const int l = lo[k] - 1;
                /* only entries between the first and last non-zero end value can be non-zero */
                int e0 = n_lo[k] - t, h = n_hi[k] - t + 1;
                if (h > hi[k]) h = hi[k];
                if (e0 < 0) e0 = 0;
                if (n_hi[k] < 0 || e0 >= h) { bs[k] = 0.0; Bs[tm * K + k] = 0.0; continue; }
                for (int e = e0; e < l && e < h; ++e) u[e] *= f;
                double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0; /* four partial sums: vectorizes */
                int d = l > e0 ? l : e0;
                for (; d + 3 < h; d += 4) {
                    const double u0 = u[d] * f, u1 = u[d + 1] * f, u2 = u[d + 2] * f, u3 = u[d + 3] * f;
                    u[d] = u0; u[d + 1] = u1; u[d + 2] = u2; u[d + 3] = u3;
                    s0 += u0 * p[d]; s1 += u1 * p[d + 1]; s2 += u2 * p[d + 2]; s3 += u3 * p[d + 3];
                    r[d] += c * u0; r[d + 1] += c * u1; r[d + 2] += c * u2; r[d + 3] += c * u3;
                }
                for (; d < h; ++d) { const double ud = u[d] * f; u[d] = ud; s0 += ud * p[d]; r[d] += c * ud; }
                const double s = (s0 + s1) + (s2 + s3);
                bs[k] = s;
                Bs[tm * K + k] = s;
                /* drop the far end of the live range where it has underflowed to 0 (or left
                   the window for good): zeros stay zeros, so the sums are unchanged */
                int nh = n_hi[k] < t + hi[k] - 1 ? n_hi[k] : t + hi[k] - 1;
                while (nh >= t && U[k * W + nh] == 0.0) --nh;
                if (nh < t) { n_lo[k] = T; n_hi[k] = -1; } else n_hi[k] = nh;
            }
            if (t) {
                const int fl = flags[(long)(t - 1) * M + m];
                for (int i = 0; i < K; ++i) {
                    double s = 0.0;
                    if (fl == 2) for (int n = 0; n < nz[i]; ++n) s += A[i * K + ix[i * K + n]] * bs[ix[i * K + n]];
                    v[i] = fl == 1 ? 1.0 : s;
                }
            }
        }
    }
    FTZ_OFF;
    return 0;
}

/* Scales of the backward pass (segment_forward_backward, _scales_numpy): from the forward's
   logz (T, M) and ends (T, M, K), per sequence of length len[m]: the cumulative normalizers
   Lf_t (forward) and logY_t (the steps after t, backward), log_p (M) = Lf_last + log sum_k
   ends_last, lys (T, M) = -logy_{t+1}, logc = Lf_{t-1} + logY_t - log_p and
   lce = Lf_t + logY_{t+1} - log_p (-inf after the end or for an impossible sequence), the
   flags of the backward pass; the caller exponentiates (numpy's exp, as in the numpy code).
   Same order of sums as numpy. work: 3 T doubles. Returns 1, or 0 when some log weight is
   not below 700 (the caller then forms the products in logs). */
int occtrl_hsmm_scales(int T, int M, int K, const int *len, const double *logz, const double *ends,
                       double *log_p, double *lys, double *logc, double *lce, int *flags, double *work) {
    double *Lf = work, *logy = work + T, *logY = work + 2 * T;
    int in_range = 1;
    for (int m = 0; m < M; ++m) {
        const int n = len[m], last = n - 1;
        double s = 0.0;
        for (int t = 0; t < T; ++t) { s += logz[(long)t * M + m]; Lf[t] = s; }
        double e = 0.0;
        for (int k = 0; k < K; ++k) e += ends[((long)last * M + m) * K + k];
        const double lp = Lf[last] + __builtin_log(e);
        log_p[m] = lp;
        const int ok = __builtin_isfinite(lp);
        const double lps = ok ? lp : 0.0;
        for (int t = 0; t < T; ++t) logy[t] = ok && t < n ? logz[(long)t * M + m] : 0.0;
        double r = 0.0;
        for (int t = T - 1; t >= 0; --t) { r += logy[t]; logY[t] = r - logy[t]; }
        for (int t = 0; t < T; ++t) {
            const long tm = (long)t * M + m;
            lys[tm] = t < T - 1 ? -logy[t + 1] : 0.0;
            flags[tm] = t == last ? 1 : (t < last ? 2 : 0);
            if (ok && t < n) {
                const double a = ((t ? Lf[t - 1] : 0.0) + logY[t]) - lps;
                const double b = (Lf[t] + (t < T - 1 ? logY[t + 1] : 0.0)) - lps;
                if (!(a < 700.0 && b < 700.0)) in_range = 0;
                logc[tm] = a;
                lce[tm] = b;
            } else {
                logc[tm] = -__builtin_inf();
                lce[tm] = -__builtin_inf();
            }
        }
    }
    return in_range;
}

/* Posterior assembly (segment_forward_backward): for sequence m of length len[m],
   seg_start = (c starts) Bs, seg_end = ce ends V (eq. 44's segment posteriors); gamma (M, T, K)
   = cumulative starts minus the ends before t, clipped at 0, normalized per step (0 after the
   end); init (K) the starts at t = 0; C (K, K) the sums over t of c_t ends_{t-1}(i) Bs_t(j)
   (times a_ij: the expected transitions). Same order of sums as the numpy code. */
int occtrl_hsmm_posteriors(int T, int M, int K, const int *len, const double *starts, const double *Bs,
                           const double *ends, const double *V, const double *c, const double *ce,
                           double *gamma, double *init, double *C, double *work) {
    FTZ_ON;
    double *cs = work, *cz = work + K, *g = cz + K;
    for (int k = 0; k < K; ++k) init[k] = 0.0;
    for (int k = 0; k < K * K; ++k) C[k] = 0.0;
    for (int m = 0; m < M; ++m) {
        double *go = gamma + (long)m * T * K;
        for (int k = 0; k < K; ++k) { cs[k] = 0.0; cz[k] = 0.0; }
        for (int t = 0; t < T; ++t) {
            const long tm = (long)t * M + m;
            const double *sw = starts + tm * K, *bs = Bs + tm * K;
            double tot = 0.0;
            for (int k = 0; k < K; ++k) {
                cs[k] += (c[tm] * sw[k]) * bs[k];
                const double v = t ? cs[k] - cz[k] : cs[k];
                g[k] = v > 0.0 ? v : 0.0;
                tot += g[k];
            }
            if (t == 0) for (int k = 0; k < K; ++k) init[k] += (c[tm] * sw[k]) * bs[k];
            const double sc = t < len[m] ? 1.0 / (tot > 2.2250738585072014e-308 ? tot : 2.2250738585072014e-308) : 0.0;
            for (int k = 0; k < K; ++k) go[(long)t * K + k] = g[k] * sc;
            const double *en = ends + tm * K, *vv = V + tm * K;
            for (int k = 0; k < K; ++k) cz[k] += ce[tm] * en[k] * vv[k];
            if (t && c[tm] != 0.0) {
                const double *ep = ends + ((long)(t - 1) * M + m) * K;
                for (int i = 0; i < K; ++i) {
                    const double f = c[tm] * ep[i];
                    if (f != 0.0) for (int j = 0; j < K; ++j) C[i * K + j] += f * bs[j];
                }
            }
        }
    }
    FTZ_OFF;
    return 0;
}

/* Flush-to-zero for a block of numpy work (see flush_denormals): returns the old MXCSR. */
unsigned occtrl_ftz_enter(void) {
#if defined(__SSE2__)
    const unsigned old = _mm_getcsr();
    _mm_setcsr(old | 0x8040);
    return old;
#else
    return 0u;
#endif
}

void occtrl_ftz_exit(unsigned old) {
#if defined(__SSE2__)
    _mm_setcsr(old);
#else
    (void)old;
#endif
}
"""


def _ptr(a: np.ndarray) -> int:
    return a.ctypes.data


def _declare(lib: ctypes.CDLL) -> None:
    p, i = ctypes.c_void_p, ctypes.c_int
    lib.occtrl_hsmm_forward.restype = i
    lib.occtrl_hsmm_forward.argtypes = [i, i, i, i] + [p] * 11
    lib.occtrl_hsmm_backward.restype = i
    lib.occtrl_hsmm_backward.argtypes = [i, i, i, i] + [p] * 13
    lib.occtrl_hsmm_scales.restype = i
    lib.occtrl_hsmm_scales.argtypes = [i, i, i] + [p] * 9
    lib.occtrl_hsmm_posteriors.restype = i
    lib.occtrl_hsmm_posteriors.argtypes = [i, i, i] + [p] * 11
    lib.occtrl_ftz_enter.restype = ctypes.c_uint
    lib.occtrl_ftz_enter.argtypes = []
    lib.occtrl_ftz_exit.restype = None
    lib.occtrl_ftz_exit.argtypes = [ctypes.c_uint]


@contextlib.contextmanager
def flush_denormals() -> Iterator[None]:
    """Run a block of numpy work with denormal numbers flushed to zero (x86 FTZ/DAZ).

    Scaled recursions multiply probabilities hundreds of orders of magnitude apart; their
    products pass through the denormal range (below 2.2e-308) on their way to 0, where
    x86 arithmetic, BLAS included, runs 10-100 times slower. Values of that size are far
    below the resolution of any result (the recursions normalize every step to sum to one),
    so they are set to 0 instead: log-likelihoods are unchanged to rounding, a posterior
    probability of 1e-80 may come out as 0. The thread's previous mode is restored on
    exit; without the compiled kernel this does nothing (the same numbers, more slowly)."""
    lib_ = lib()
    if lib_ is None:
        yield
        return
    old = lib_.occtrl_ftz_enter()
    try:
        yield
    finally:
        lib_.occtrl_ftz_exit(old)


def support(pmf: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """1-based first and last duration with non-zero probability of every state, (K,) each
    (a state with an all-zero row gets the empty support ``lo = 1, hi = 0``)."""
    nz = pmf > 0
    any_ = nz.any(axis=1)
    lo = np.where(any_, np.argmax(nz, axis=1) + 1, 1)
    hi = np.where(any_, pmf.shape[1] - np.argmax(nz[:, ::-1], axis=1), 0)
    return lo.astype(np.int32), hi.astype(np.int32)


def forward_c(
    lib: ctypes.CDLL, bt: np.ndarray, startprob: np.ndarray, transmat: np.ndarray, pmf: np.ndarray, sup: tuple[np.ndarray, np.ndarray] | None = None
) -> tuple[np.ndarray, ...]:
    """``segment_forward`` by the C kernel: ``(ends, starts, filtered, log_z)``; ``sup``:
    ``support(pmf)`` if the caller has it."""
    T, M, K = bt.shape
    D = pmf.shape[1]
    bt, pi, A, P = (np.ascontiguousarray(x, dtype=float) for x in (bt, startprob, transmat, pmf))
    lo, hi = support(P) if sup is None else sup
    ends, starts, filt = (np.empty((T, M, K)) for _ in range(3))
    logz = np.empty((T, M))
    work = np.empty(K * (T + D) + 11 * K + K * (D + 1) + K * K)
    lib.occtrl_hsmm_forward(T, M, K, D, *map(_ptr, (bt, pi, A, P, lo, hi, ends, starts, filt, logz, work)))
    np.log(logz, out=logz)  # the kernel wrote the normalizers z
    return ends, starts, filt, logz


def backward_c(
    lib: ctypes.CDLL,
    bt: np.ndarray,
    ys: np.ndarray,
    cw: np.ndarray,
    S: np.ndarray,
    flags: np.ndarray,
    transmat: np.ndarray,
    pmf: np.ndarray,
    sup: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The backward loop of ``segment_forward_backward`` by the C kernel: ``(V, Bs, dur)``
    with ``dur`` (K, D) the expected segment counts per state and duration; the arguments
    of ``_backward_numpy`` are ``btb = bt ys[..., None]``, ``wst = cw[..., None] S``
    (formed in the loop: no (T, M, K) temporaries); ``sup``: ``support(pmf)`` if known."""
    T, M, K = bt.shape
    D = pmf.shape[1]
    bt, ys, cw, S, A, P = (np.ascontiguousarray(x, dtype=float) for x in (bt, ys, cw, S, transmat, pmf))
    flags = np.ascontiguousarray(flags, dtype=np.int32)
    lo, hi = support(P) if sup is None else sup
    V, Bs = np.empty((T, M, K)), np.empty((T, M, K))
    R = np.zeros((K, D))
    work = np.empty(K * (T + D) + 4 * K + K * K)
    lib.occtrl_hsmm_backward(T, M, K, D, *map(_ptr, (bt, ys, cw, S, flags, A, P, lo, hi, V, Bs, R, work)))
    return V, Bs, P * R


def scales_c(lib: ctypes.CDLL, log_z: np.ndarray, ends: np.ndarray, lengths: np.ndarray) -> tuple[np.ndarray, ...] | None:
    """The scales of ``_scales_numpy`` by the C kernel, with the weights exponentiated:
    ``(log_p, ys, c, ce, flags)`` (``c = exp(logc)``, ``ce = exp(lce)``), or None when some
    log weight reaches 700 (the caller then forms the products in logs)."""
    T, M, K = ends.shape
    log_z, ends = np.ascontiguousarray(log_z, dtype=float), np.ascontiguousarray(ends, dtype=float)
    n = np.ascontiguousarray(lengths, dtype=np.int32)
    log_p, (ys, c, ce), flags = np.empty(M), (np.empty((T, M)) for _ in range(3)), np.empty((T, M), dtype=np.int32)
    work = np.empty(3 * T)
    ok = lib.occtrl_hsmm_scales(T, M, K, *map(_ptr, (n, log_z, ends, log_p, ys, c, ce, flags, work)))
    if not ok:
        return None
    for x in (ys, c, ce):  # numpy's exp (vectorized), as in _scales_numpy
        np.exp(x, out=x)
    return log_p, ys, c, ce, flags


def posteriors_c(
    lib: ctypes.CDLL, lengths: np.ndarray, starts: np.ndarray, Bs: np.ndarray, ends: np.ndarray, V: np.ndarray, c: np.ndarray, ce: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The posterior assembly of ``segment_forward_backward`` by the C kernel (the numbers of
    ``_posteriors_numpy`` from ``seg_start = (c starts) Bs``, ``seg_end = ce ends V``,
    ``cF = c ends_{t-1}``): ``(gamma (M, T, K), init (K,), C (K, K))``."""
    T, M, K = starts.shape
    starts, Bs, ends, V, c, ce = (np.ascontiguousarray(x, dtype=float) for x in (starts, Bs, ends, V, c, ce))
    n = np.ascontiguousarray(lengths, dtype=np.int32)
    gamma, init, C = np.empty((M, T, K)), np.empty(K), np.empty((K, K))
    work = np.empty(3 * K)
    lib.occtrl_hsmm_posteriors(T, M, K, *map(_ptr, (n, starts, Bs, ends, V, c, ce, gamma, init, C, work)))
    return gamma, init, C


def _self_test(lib: ctypes.CDLL) -> bool:
    """Both passes against the numpy loops on a small random batch (sequences of different
    lengths, a sparse pmf): a wrong or stale build fails."""
    rng = np.random.default_rng(7)
    T, M, K, D = 12, 2, 3, 5
    bt = rng.uniform(0.05, 1.0, (T, M, K))
    bt[9:, 1] = 1.0  # sequence 1 ends at step 8
    pi = rng.dirichlet(np.ones(K))
    A = rng.dirichlet(np.ones(K), size=K)
    pmf = rng.dirichlet(np.ones(D), size=K)
    pmf[0, 0] = pmf[1, -1] = 0.0
    pmf /= pmf.sum(1, keepdims=True)
    ok = all(np.allclose(a, b, rtol=1e-10, atol=1e-13) for a, b in zip(forward_c(lib, bt, pi, A, pmf), _segment_forward_numpy(bt, pi, A, pmf)))
    flags = np.full((T, M), 2, dtype=np.int32)
    flags[-1, 0], flags[8, 1], flags[9:, 1] = 1, 1, 0
    S, ys, cw = rng.uniform(0.0, 1.0, (T, M, K)), rng.uniform(0.5, 2.0, (T, M)), rng.uniform(0.5, 2.0, (T, M))
    got = backward_c(lib, bt, ys, cw, S, flags, A, pmf)
    ref = _backward_numpy(bt * ys[..., None], cw[..., None] * S, flags, A, pmf)
    ok = ok and all(np.allclose(a, b, rtol=1e-10, atol=1e-13) for a, b in zip(got, ref))
    lengths = np.array([T, 9])
    c, ce = rng.uniform(0.5, 2.0, (2, T, M))
    c[9:, 1] = ce[9:, 1] = 0.0
    V, Bs = got[:2]
    ref = _posteriors_numpy(c[..., None] * S * Bs, ce[..., None] * bt * V, c[1:, :, None] * bt[:-1], Bs, np.arange(T)[None] < lengths[:, None])
    got = posteriors_c(lib, lengths, S, Bs, bt, V, c, ce)
    ok = ok and all(np.allclose(a, b, rtol=1e-10, atol=1e-13) for a, b in zip(got, ref))
    # the scales, with an impossible sequence (no mass ending at its last step)
    ends = rng.uniform(0.1, 1.0, (T, M, K))
    ends[lengths[1] - 1, 1] = 0.0
    got, ref = scales_c(lib, np.log(bt[..., 0]), ends, lengths), _scales_numpy(np.log(bt[..., 0]), ends, lengths)
    ref = ref[:2] + (np.exp(ref[2]), np.exp(ref[3])) + ref[4:]
    return ok and got is not None and all(np.allclose(a, b, rtol=1e-10, atol=1e-13) for a, b in zip(got, ref))


def lib() -> ctypes.CDLL | None:
    """The compiled kernel, or None (numpy then runs; see :mod:`occtrl._kernel`)."""
    return _kernel.load("hsmm", _C_SOURCE, _declare, _self_test)
