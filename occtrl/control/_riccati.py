"""The time recursions of LQT/LQR: the Riccati backward pass and the affine-policy rollout.

Functional core shared by :func:`occtrl.control.lqt` (recursive and augmented forms) and
:func:`occtrl.control.finite_horizon_lqr`. Conventions (0-based steps, ``t = 0 .. T-1``):
value function ``V_t(x) = x' P_t x - 2 p_t' x + const`` of the cost-to-go
``sum_{s>=t} (x_s - mu_s)' Q_s (x_s - mu_s) + u_s' R_s u_s``, policy ``u_t = k_t - K_t x_t``::

    H_t = R_t + B_t' P_{t+1} B_t
    K_t = H_t^{-1} B_t' P_{t+1} A_t,     k_t = H_t^{-1} B_t' p_{t+1}          # eq. (56)-(57)
    P_t = Q_t + A_t' P_{t+1} (A_t - B_t K_t)                                    # eq. (53)
    p_t = Q_t mu_t + (A_t - B_t K_t)' p_{t+1}                                   # eq. (54)

from ``P_{T-1} = Q_{T-1}``, ``p_{T-1} = Q_{T-1} mu_{T-1}`` (the chapter writes the linear
term as ``d_t`` on the tracking error; ``p_t`` is the same information on the state).

Square-root information form. Written as above, eq. (53)-(54) subtract large, nearly
equal terms whenever a stiff step (large ``Q``, small ``R``) precedes free ones: with
``R = 1e-8`` and via-points of precision ``1e10`` the commands come out wrong by 100s while
the problem itself is well posed. We therefore carry a factor of the value function,
``V_t(x) = |S_t x - s_t|^2 + c_t`` (``P_t = S_t' S_t``, ``p_t = S_t' s_t``), and obtain every
step from two orthogonal (Householder QR) reductions, which never form a difference::

    QR [[R^1/2, 0, 0], [S B, S A, s]] = [[H^1/2, G, g], [0, Z, z]]  ->  K = H^-1/2 G, k = H^-1/2 g
    QR [[W_t, W_t mu_t], [Z, z]]      = [[S_t, s_t], [0, *]]        with W_t' W_t = Q_t

(``H^1/2' H^1/2 = R + B'PB`` and ``Z'Z = A'PA - A'PB H^-1 B'PA``: eq. (53)-(57) exactly).
``H`` is positive definite by construction. The rows are sorted by size before each
reduction (large first), which makes Householder QR accurate row by row on stiff
problems. Against a 60-digit solution (``R`` from 1e-20, ``Q`` up to 1e14, ``dt = 0.5``)
the commands are accurate to ~1e-14 relative, where the direct form was off by 10^2..10^3.

The loop is sequential in time and its matrices are tiny (n ~ 4-20): in numpy each step
costs tens of microseconds of call overhead for well under one of arithmetic, so the same
loop is also written in C (below), compiled once into a private per-user cache by
:mod:`._kernel` and called through :mod:`ctypes`. Without a compiler the numpy loop runs
(one :class:`~occtrl.exceptions.KernelWarning`) and gives the same numbers.
"""

from __future__ import annotations

import ctypes

import numpy as np
import scipy.linalg

from .. import _kernel
from ..exceptions import InputError

_C_SOURCE = r"""
#include <float.h>
#include <math.h>
#include <string.h>

/* Householder QR, R factor only, of the r x c matrix whose rows are R[0..r-1] (pointers).
   On return the upper triangle of its first min(r, c) rows holds R (M = Q R); entries
   below are 0. */
static void qr_r(double **R, int r, int c) {
    const int kmax = r < c ? r : c;
    for (int k = 0; k < kmax; ++k) {
        double ss = 0.0;
        for (int i = k; i < r; ++i) ss += R[i][k] * R[i][k];
        double norm = sqrt(ss);
        if (!(norm > 1e-150 && norm < 1e150)) {  /* rescale against under- or overflow */
            double scale = 0.0;
            for (int i = k; i < r; ++i) scale = fmax(scale, fabs(R[i][k]));
            if (scale == 0.0) continue;
            ss = 0.0;
            for (int i = k; i < r; ++i) { double a = R[i][k] / scale; ss += a * a; }
            norm = scale * sqrt(ss);
        }
        const double x0 = R[k][k], beta = -copysign(norm, x0);
        const double tau = (beta - x0) / beta, inv = 1.0 / (x0 - beta);
        for (int i = k + 1; i < r; ++i) R[i][k] *= inv;   /* v = [1, R[k+1:][k]] */
        for (int j = k + 1; j < c; ++j) {
            double w = R[k][j];
            for (int i = k + 1; i < r; ++i) w += R[i][k] * R[i][j];
            w *= tau;
            R[k][j] -= w;
            for (int i = k + 1; i < r; ++i) R[i][j] -= w * R[i][k];
        }
        R[k][k] = beta;
        for (int i = k + 1; i < r; ++i) R[i][k] = 0.0;
    }
}

/* Row pointers R[0..r-1] (r <= 128, rows of c entries) ordered by decreasing max-abs entry:
   Householder QR of a row-scaled matrix is accurate row by row only with large rows first
   (Powell & Reid 1969, Cox & Higham 1998). Insertion sort: r is small. */
static void sort_rows(double **R, int r, int c) {
    double size[128];
    for (int i = 0; i < r; ++i) {
        double *row = R[i], a = 0.0;
        for (int l = 0; l < c; ++l) a = fmax(a, fabs(row[l]));
        int j = i;
        for (; j > 0 && size[j - 1] < a; --j) { size[j] = size[j - 1]; R[j] = R[j - 1]; }
        size[j] = a;
        R[j] = row;
    }
}

/* P = S'S, p = S's for an upper-triangular S (n x n, n). */
static void value(const double *S, const double *s, int n, double *P, double *p) {
    for (int i = 0; i < n; ++i) {
        for (int j = i; j < n; ++j) {
            double a = 0.0;
            for (int l = 0; l <= i; ++l) a += S[l * n + i] * S[l * n + j];
            P[i * n + j] = a;
            P[j * n + i] = a;
        }
        double b = 0.0;
        for (int l = 0; l <= i; ++l) b += S[l * n + i] * s[l];
        p[i] = b;
    }
}

/* W (T, n, n) with W_t' W_t = Q_t for symmetric PSD Q (T, n, n), by Cholesky with symmetric
   pivoting; it stops where the largest remaining pivot is <= n eps max diag(Q_t) (LAPACK
   dpstrf's rule) and leaves the rows past that numerical rank zero. work: n n doubles. */
void occtrl_psd_factor(int T, int n, const double *Q, double *W, double *work) {
    const int nn = n * n;
    int piv[64];
    for (int t = 0; t < T; ++t) {
        double *L = work, *Wt = W + (size_t)t * nn, dmax = 0.0;
        memcpy(L, Q + (size_t)t * nn, sizeof(double) * nn);
        memset(Wt, 0, sizeof(double) * nn);
        for (int i = 0; i < n; ++i) { piv[i] = i; dmax = fmax(dmax, L[i * n + i]); }
        const double tol = n * DBL_EPSILON * dmax;
        int rank = 0;
        for (int k = 0; k < n; ++k) {
            int j = k;
            for (int i = k + 1; i < n; ++i) if (L[i * n + i] > L[j * n + j]) j = i;
            if (!(L[j * n + j] > tol)) break;
            if (j != k) {  /* swap rows and columns k, j (the factor's columns < k move with the rows) */
                for (int c = 0; c < n; ++c) { double a = L[k * n + c]; L[k * n + c] = L[j * n + c]; L[j * n + c] = a; }
                for (int c = 0; c < n; ++c) { double a = L[c * n + k]; L[c * n + k] = L[c * n + j]; L[c * n + j] = a; }
                int a = piv[k]; piv[k] = piv[j]; piv[j] = a;
            }
            const double d = sqrt(L[k * n + k]);
            L[k * n + k] = d;
            for (int i = k + 1; i < n; ++i) L[i * n + k] /= d;
            for (int i = k + 1; i < n; ++i)
                for (int c = k + 1; c < n; ++c) L[i * n + c] -= L[i * n + k] * L[c * n + k];
            rank = k + 1;
        }
        for (int c = 0; c < rank; ++c)  /* Q = (Pi L)(Pi L)', W = (Pi L)' */
            for (int i = c; i < n; ++i) Wt[c * n + piv[i]] = L[i * n + c];
    }
}

/* Backward pass in square-root information form (see the Python module docstring).
   A: (T-1 or 1, n, n), B: (T-1 or 1, n, m), Rh: (T-1 or 1, m, m) upper with R = Rh'Rh,
   W: (T, n, n) with W'W = Q, w: (T, n) = W mu. Outputs P (T, n, n), p (T, n), K (T-1, m, n),
   k (T-1, m). work: (m+n)(m+n+1) + n(n+1) + n(n+1) doubles (m + n <= 128, 2n <= 128). affine: the last state is the
   constant 1 of an augmented system (eq. 58); the constant of V (S[n-1][n-1]) is then
   dropped after every step: it does not change the policy and, carried, it would mix a
   large entry into small ones.
   Returns 0, or t + 1 when R_t + B'P_{t+1}B is numerically singular at step t. */
int occtrl_riccati(int T, int n, int m,
                   const double *A, int tvA, const double *B, int tvB,
                   const double *W, const double *w, const double *Rh, int tvR, int affine,
                   double *P, double *p, double *K, double *k, double *work) {
    const int nn = n * n, nm = n * m, mm = m * m, c1 = m + n + 1, c2 = n + 1;
    double *M1 = work, *Wb = M1 + (m + n) * c1, *S = Wb + n * c2, *s = S + nn;
    double *r1[128], *r2[128];
    /* S_{T-1}: the triangular factor of [W | w] at the last step */
    for (int i = 0; i < n; ++i) {
        memcpy(Wb + i * c2, W + (size_t)(T - 1) * nn + i * n, sizeof(double) * n);
        Wb[i * c2 + n] = w[(size_t)(T - 1) * n + i];
        r2[i] = Wb + i * c2;
    }
    sort_rows(r2, n, c2);
    qr_r(r2, n, c2);
    for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) S[i * n + j] = j < i ? 0.0 : r2[i][j];
        s[i] = r2[i][n];
    }
    if (affine) S[nn - 1] = 0.0;
    value(S, s, n, P + (size_t)(T - 1) * nn, p + (size_t)(T - 1) * n);
    for (int t = T - 2; t >= 0; --t) {
        const double *At = A + (tvA ? (size_t)t * nn : 0), *Bt = B + (tvB ? (size_t)t * nm : 0);
        const double *Rt = Rh + (tvR ? (size_t)t * mm : 0);
        const double *Wt = W + (size_t)t * nn, *wt = w + (size_t)t * n;
        double *Kt = K + (size_t)t * nm, *kt = k + (size_t)t * m;
        /* M1 = [[Rh, 0, 0], [S B, S A, s]] */
        for (int i = 0; i < m; ++i) {
            double *row = M1 + i * c1;
            for (int j = 0; j < c1; ++j) row[j] = j < m ? Rt[i * m + j] : 0.0;
            r1[i] = row;
        }
        for (int i = 0; i < n; ++i) {
            double *row = M1 + (m + i) * c1;
            for (int j = 0; j < m + n; ++j) row[j] = 0.0;
            for (int l = i; l < n; ++l) {  /* S upper triangular */
                const double a = S[i * n + l];
                for (int j = 0; j < m; ++j) row[j] += a * Bt[l * m + j];
                for (int j = 0; j < n; ++j) row[m + j] += a * At[l * n + j];
            }
            row[m + n] = s[i];
            r1[m + i] = row;
        }
        sort_rows(r1, m + n, c1);
        qr_r(r1, m + n, c1);
        /* [K_t | k_t] = H^-1/2 [G | g], back substitution on the upper m x m block */
        for (int i = m - 1; i >= 0; --i) {
            const double d = r1[i][i];
            if (!(fabs(d) > 0.0) || isinf(d)) return t + 1;
            for (int j = 0; j <= n; ++j) {
                double a = r1[i][m + j];
                for (int l = i + 1; l < m; ++l) a -= r1[i][l] * (j < n ? Kt[l * n + j] : kt[l]);
                if (j < n) Kt[i * n + j] = a / d; else kt[i] = a / d;
            }
        }
        /* [[W_t, w_t], [Z, z]] -> [S_t, s_t]; the Z rows are read in place from M1 */
        for (int i = 0; i < n; ++i) {
            memcpy(Wb + i * c2, Wt + i * n, sizeof(double) * n);
            Wb[i * c2 + n] = wt[i];
            r2[i] = Wb + i * c2;
            r2[n + i] = r1[m + i] + m;
        }
        sort_rows(r2, 2 * n, c2);
        qr_r(r2, 2 * n, c2);
        for (int i = 0; i < n; ++i) {
            for (int j = 0; j < n; ++j) S[i * n + j] = j < i ? 0.0 : r2[i][j];
            s[i] = r2[i][n];
        }
        if (affine) S[nn - 1] = 0.0;
        value(S, s, n, P + (size_t)t * nn, p + (size_t)t * n);
    }
    return 0;
}

/* Rollout x_{t+1} = A x_t + B u_t with u_t = k_t - K_t x_t. x: (T, n) with x[0] set, u: (T-1, m). */
void occtrl_rollout(int T, int n, int m, const double *A, int tvA, const double *B, int tvB,
                    const double *K, const double *k, double *x, double *u) {
    const int nn = n * n, nm = n * m;
    for (int t = 0; t < T - 1; ++t) {
        const double *At = A + (tvA ? (size_t)t * nn : 0), *Bt = B + (tvB ? (size_t)t * nm : 0);
        const double *Kt = K + (size_t)t * nm, *kt = k + (size_t)t * m, *xt = x + (size_t)t * n;
        double *ut = u + (size_t)t * m, *xn = x + (size_t)(t + 1) * n;
        for (int i = 0; i < m; ++i) {
            double a = kt[i];
            for (int j = 0; j < n; ++j) a -= Kt[i * n + j] * xt[j];
            ut[i] = a;
        }
        for (int i = 0; i < n; ++i) {
            double a = 0.0;
            for (int j = 0; j < n; ++j) a += At[i * n + j] * xt[j];
            for (int j = 0; j < m; ++j) a += Bt[i * m + j] * ut[j];
            xn[i] = a;
        }
    }
}
"""

_MAX_N = 64  # the C buffers (pivots, row order); larger problems use the numpy code


def _declare(lib: ctypes.CDLL) -> None:
    dptr, i = ctypes.c_void_p, ctypes.c_int  # arrays go as raw addresses (a.ctypes.data): cheapest call
    lib.occtrl_psd_factor.restype = None
    lib.occtrl_psd_factor.argtypes = [i, i, dptr, dptr, dptr]
    lib.occtrl_riccati.restype = ctypes.c_int
    lib.occtrl_riccati.argtypes = [i, i, i, dptr, i, dptr, i, dptr, dptr, dptr, i, i, dptr, dptr, dptr, dptr, dptr]
    lib.occtrl_rollout.restype = None
    lib.occtrl_rollout.argtypes = [i, i, i, dptr, i, dptr, i, dptr, dptr, dptr, dptr]


def _self_test(lib: ctypes.CDLL) -> bool:
    """The library's factor, Riccati pass and rollout against the numpy code on a small,
    time-varying case with a rank-deficient precision (a wrong or stale build fails)."""
    rng = np.random.default_rng(12345)
    T, n, m = 5, 3, 2
    A = np.eye(n) + 0.3 * rng.standard_normal((T - 1, n, n))
    B = rng.standard_normal((T - 1, n, m))
    L = rng.standard_normal((T, n, n))
    Q = L @ np.swapaxes(L, 1, 2)
    Q[2] = np.outer(L[2, 0], L[2, 0])  # rank 1
    Rh = np.triu(rng.standard_normal((m, m))) + 2.0 * np.eye(m)
    W_c = _psd_factor_c(lib, Q)
    if not np.allclose(np.swapaxes(W_c, 1, 2) @ W_c, Q, rtol=1e-12, atol=1e-12):
        return False
    w = np.einsum("tij,tj->ti", W_c, rng.standard_normal((T, n)))
    for affine in (False, True):
        ref = _riccati_numpy(A, B, W_c, w, Rh, affine)
        got = _riccati_c(lib, A, B, W_c, w, Rh, affine)
        if not all(np.allclose(a, b, rtol=1e-10, atol=1e-10) for a, b in zip(got, ref)):
            return False
    x0 = rng.standard_normal(n)
    return all(np.allclose(a, b, rtol=1e-12, atol=1e-12) for a, b in zip(_rollout_c(lib, A, B, ref[2], ref[3], x0), _rollout_numpy(A, B, ref[2], ref[3], x0)))


def _lib() -> ctypes.CDLL | None:
    return _kernel.load("riccati", _C_SOURCE, _declare, _self_test)


def kernel_available() -> bool:
    """True when the compiled Riccati kernel is in use (else the numpy loop)."""
    return _lib() is not None


def _pick(backend: str) -> ctypes.CDLL | None:
    if backend not in ("auto", "c", "numpy"):
        raise InputError(f"backend must be 'auto', 'c' or 'numpy', got {backend!r}")
    lib = None if backend == "numpy" else _lib()
    if backend == "c" and lib is None:
        raise InputError("backend='c': the compiled Riccati kernel is not available (see the KernelWarning)")
    return lib


# ---------------------------------------------------------------------------- factors
def psd_factor(Q: np.ndarray, backend: str = "auto") -> np.ndarray:
    """``W`` with ``W_t' W_t = Q_t`` for symmetric PSD ``Q`` (T, n, n) (rank-deficient allowed).

    C: pivoted Cholesky (rows past the numerical rank are zero); numpy: Cholesky when every
    ``Q_t`` is positive definite, else the eigen-decomposition. Both give the same ``W'W``
    and drop what is below ``n eps max(diag or eigenvalues)`` (rounding level).
    """
    lib = _pick(backend)
    if lib is not None and Q.shape[-1] <= _MAX_N:
        return _psd_factor_c(lib, Q)
    try:
        return np.swapaxes(np.linalg.cholesky(Q), -1, -2)
    except np.linalg.LinAlgError:
        lam, V = np.linalg.eigh(Q)
        tol = Q.shape[-1] * np.finfo(float).eps * lam.max(axis=-1, keepdims=True)  # as the C rule
        return np.sqrt(np.where(lam > tol, lam, 0.0))[..., :, None] * np.swapaxes(V, -1, -2)


def control_factor(R: np.ndarray) -> np.ndarray:
    """Upper-triangular ``R^1/2`` with ``R = R^1/2' R^1/2`` for PD ``R`` (m, m) or (T-1, m, m)."""
    return np.ascontiguousarray(np.swapaxes(np.linalg.cholesky(R), -1, -2))


def _psd_factor_c(lib: ctypes.CDLL, Q: np.ndarray) -> np.ndarray:
    T, n = Q.shape[0], Q.shape[-1]
    Qc = np.ascontiguousarray(Q, dtype=float)
    W = np.empty((T, n, n))
    work = np.empty(n * n)
    lib.occtrl_psd_factor(T, n, Qc.ctypes.data, W.ctypes.data, work.ctypes.data)
    return W


# ---------------------------------------------------------------------------- backward pass
def riccati(
    A: np.ndarray, B: np.ndarray, W: np.ndarray, w: np.ndarray, Rh: np.ndarray, backend: str = "auto", affine: bool = False
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Backward Riccati pass of the tracking problem (eq. 53-57), square-root information form.

    Args:
        A: (n, n) or (T-1, n, n).
        B: (n, m) or (T-1, n, m).
        W: precision factors (T, n, n), ``W_t' W_t = Q_t`` (:func:`psd_factor`).
        w: ``W_t mu_t`` (T, n).
        Rh: control weight factors (m, m) or (T-1, m, m), upper triangular with
            ``R_t = Rh_t' Rh_t`` (:func:`control_factor`).
        backend: ``"auto"`` (C kernel when available), ``"c"`` or ``"numpy"``.
        affine: the last state is the constant 1 of an augmented system (eq. 58): the
            constant of the value function (``P[:, -1, -1]``'s share that no state
            explains) is dropped at every step; it does not change the policy.

    Returns:
        ``P`` (T, n, n), ``p`` (T, n), ``K`` (T-1, m, n), ``k`` (T-1, m).

    Raises:
        InputError: if ``R_t + B' P_{t+1} B`` is numerically singular at some step (only
            when ``R`` itself is, relative to ``B'PB``, singular to working precision).
    """
    lib = _pick(backend)
    if lib is None or W.shape[-1] > _MAX_N or W.shape[-1] + B.shape[-1] > 2 * _MAX_N:
        return _riccati_numpy(A, B, W, w, Rh, affine)
    return _riccati_c(lib, A, B, W, w, Rh, affine)


def _riccati_c(lib, A, B, W, w, Rh, affine=False):
    T, n = w.shape
    m = B.shape[-1]
    tvA, tvB, tvR = int(A.ndim == 3), int(B.ndim == 3), int(Rh.ndim == 3)
    # inputs packed in one array, outputs and workspace in another: two address look-ups
    # (each costs about as much as a few steps of the recursion)
    parts = [A[: T - 1] if tvA else A, B[: T - 1] if tvB else B, W, w, Rh[: T - 1] if tvR else Rh]
    inp = np.concatenate([np.ravel(a) for a in parts])
    io = np.cumsum([0] + [a.size for a in parts])
    sizes = [T * n * n, T * n, (T - 1) * m * n, (T - 1) * m, (m + n) * (m + n + 1) + 2 * n * (n + 1)]
    offs = np.cumsum([0, *sizes])
    buf = np.empty(offs[-1])
    ib, ob = inp.ctypes.data, buf.ctypes.data
    i = [ib + 8 * int(off) for off in io[:5]]
    o = [ob + 8 * int(off) for off in offs[:5]]
    status = lib.occtrl_riccati(T, n, m, i[0], tvA, i[1], tvB, i[2], i[3], i[4], tvR, int(affine), o[0], o[1], o[2], o[3], o[4])
    if status:
        raise InputError(f"Riccati pass: R + B' P B is numerically singular at step {status - 1}")
    return (
        buf[offs[0] : offs[1]].reshape(T, n, n),
        buf[offs[1] : offs[2]].reshape(T, n),
        buf[offs[2] : offs[3]].reshape(T - 1, m, n),
        buf[offs[3] : offs[4]].reshape(T - 1, m),
    )


def _large_rows_first(M: np.ndarray) -> np.ndarray:
    """Rows by decreasing max-abs entry (as ``sort_rows`` in C): row-wise accurate QR."""
    return M[np.argsort(-np.abs(M).max(axis=1), kind="stable")]


def _riccati_numpy(A, B, W, w, Rh, affine=False):
    """The same pass with LAPACK's QR (``dgeqrf``) and triangular solve (``dtrtrs``) called
    directly: ``np.linalg.qr`` costs 10 x the arithmetic on these tiny matrices."""
    geqrf, trtrs = scipy.linalg.lapack.dgeqrf, scipy.linalg.lapack.dtrtrs
    T, n = w.shape
    m = B.shape[-1]
    S = np.empty((T, n, n))
    s = np.empty((T, n))
    K = np.empty((T - 1, m, n))
    k = np.empty((T - 1, m))
    U = geqrf(_large_rows_first(np.column_stack([W[-1], w[-1]])))[0]
    S[-1], s[-1] = np.triu(U[:n, :n]), U[:n, n]
    if affine:
        S[-1, -1, -1] = 0.0
    M1 = np.zeros((m + n, m + n + 1))
    M2 = np.empty((2 * n, n + 1))
    for t in range(T - 2, -1, -1):
        At = A[t] if A.ndim == 3 else A
        Bt = B[t] if B.ndim == 3 else B
        M1[:m, :m] = Rh[t] if Rh.ndim == 3 else Rh
        M1[m:, :m] = S[t + 1] @ Bt
        M1[m:, m : m + n] = S[t + 1] @ At
        M1[m:, -1] = s[t + 1]
        U = geqrf(_large_rows_first(M1))[0]
        d = np.abs(np.diag(U[:m, :m]))
        if not (np.isfinite(d).all() and (d > 0).all()):
            raise InputError(f"Riccati pass: R + B' P B is numerically singular at step {t}")
        G = trtrs(U[:m, :m], U[:m, m:])[0]  # H^-1/2 [G | g] (upper triangle of U read)
        K[t], k[t] = G[:, :n], G[:, n]
        M2[:n, :n], M2[:n, n] = W[t], w[t]
        M2[n:] = np.triu(U[m:, m:])
        U2 = geqrf(_large_rows_first(M2))[0]
        S[t], s[t] = np.triu(U2[:n, :n]), U2[:n, n]
        if affine:
            S[t, -1, -1] = 0.0
    St = np.swapaxes(S, 1, 2)
    return St @ S, np.einsum("tji,tj->ti", S, s), K, k


# ---------------------------------------------------------------------------- forward pass
def rollout(
    A: np.ndarray, B: np.ndarray, K: np.ndarray, k: np.ndarray, x0: np.ndarray, backend: str = "auto"
) -> tuple[np.ndarray, np.ndarray]:
    """States and controls of ``x_{t+1} = A_t x_t + B_t u_t``, ``u_t = k_t - K_t x_t``.

    Args:
        A, B: system matrices, constant or stacked (T-1, ...).
        K: gains (T-1, m, n); k: feedforward (T-1, m).
        x0: initial state (n,), or a batch of initial states (N, n).

    Returns:
        ``x`` (T, n) and ``u`` (T-1, m), or (N, T, n) and (N, T-1, m) for a batch.
    """
    if x0.ndim == 2:  # many starts: vectorize over them, loop over time
        return _rollout_numpy(A, B, K, k, x0)
    lib = _pick(backend)
    if lib is None:
        return _rollout_numpy(A, B, K, k, x0)
    return _rollout_c(lib, A, B, K, k, x0)


def _rollout_numpy(A, B, K, k, x0):
    T = K.shape[0] + 1
    m, n = K.shape[1:]
    x = np.empty((*x0.shape[:-1], T, n))
    u = np.empty((*x0.shape[:-1], T - 1, m))
    x[..., 0, :] = x0
    for t in range(T - 1):
        At = A[t] if A.ndim == 3 else A
        Bt = B[t] if B.ndim == 3 else B
        u[..., t, :] = k[t] - x[..., t, :] @ K[t].T
        x[..., t + 1, :] = x[..., t, :] @ At.T + u[..., t, :] @ Bt.T
    return x, u


def _rollout_c(lib, A, B, K, k, x0):
    T = K.shape[0] + 1
    m, n = K.shape[1:]
    tvA, tvB = int(A.ndim == 3), int(B.ndim == 3)
    parts = [A[: T - 1] if tvA else A, B[: T - 1] if tvB else B, K, k]
    inp = np.concatenate([np.ravel(a) for a in parts])
    io = np.cumsum([0] + [a.size for a in parts])
    buf = np.empty(T * n + (T - 1) * m)
    buf[:n] = x0
    ib, ob = inp.ctypes.data, buf.ctypes.data
    i = [ib + 8 * int(off) for off in io[:4]]
    lib.occtrl_rollout(T, n, m, i[0], tvA, i[1], tvB, i[2], i[3], ob, ob + 8 * T * n)
    return buf[: T * n].reshape(T, n), buf[T * n :].reshape(T - 1, m)
