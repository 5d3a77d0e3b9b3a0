"""The time recursions of LQT/LQR: the Riccati backward pass and the affine-policy rollout.

Functional core shared by :func:`occtrl.control.lqt` (recursive and augmented forms) and
:func:`occtrl.control.finite_horizon_lqr`. The recursion is sequential in time and its
matrices are tiny (n ~ 4-20), so in numpy each step costs several microseconds of call
overhead for well under a microsecond of arithmetic. The same loop is therefore also
written in C (about 100 lines, below), compiled once with the system C compiler into a
per-user cache directory and called through :mod:`ctypes`; when no compiler is available
the numpy loop is used and gives the same numbers (the tests compare both).

Conventions (0-based steps, ``t = 0 .. T-1``), value function
``V_t(x) = x' P_t x - 2 p_t' x + const`` of the cost-to-go
``sum_{s>=t} (x_s - mu_s)' Q_s (x_s - mu_s) + u_s' R_s u_s``; policy ``u_t = k_t - K_t x_t``::

    H_t = R_t + B_t' P_{t+1} B_t
    K_t = H_t^{-1} B_t' P_{t+1} A_t,     k_t = H_t^{-1} B_t' p_{t+1}          # eq. (56)-(57)
    P_t = Q_t + A_t' P_{t+1} (A_t - B_t K_t)                                    # eq. (53)
    p_t = Q_t mu_t + (A_t - B_t K_t)' p_{t+1}                                   # eq. (54)

from ``P_{T-1} = Q_{T-1}``, ``p_{T-1} = Q_{T-1} mu_{T-1}``. (The chapter writes the linear
term as ``d_t`` on the tracking error; ``p_t`` is the same information on the state.)
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from ..exceptions import InputError

_C_SOURCE = r"""
#include <math.h>
#include <string.h>

/* Cholesky H = L L' in place (lower triangle), m x m row-major; returns 0 if not PD. */
static int chol(double *H, int m) {
    for (int j = 0; j < m; ++j) {
        double d = H[j * m + j];
        for (int k = 0; k < j; ++k) d -= H[j * m + k] * H[j * m + k];
        if (!(d > 0.0)) return 0;
        d = sqrt(d);
        H[j * m + j] = d;
        for (int i = j + 1; i < m; ++i) {
            double s = H[i * m + j];
            for (int k = 0; k < j; ++k) s -= H[i * m + k] * H[j * m + k];
            H[i * m + j] = s / d;
        }
    }
    return 1;
}

/* Solve (L L') X = X in place, X is m x c row-major. */
static void chol_solve(const double *L, int m, double *X, int c) {
    for (int col = 0; col < c; ++col) {
        for (int i = 0; i < m; ++i) {
            double s = X[i * c + col];
            for (int k = 0; k < i; ++k) s -= L[i * m + k] * X[k * c + col];
            X[i * c + col] = s / L[i * m + i];
        }
        for (int i = m - 1; i >= 0; --i) {
            double s = X[i * c + col];
            for (int k = i + 1; k < m; ++k) s -= L[k * m + i] * X[k * c + col];
            X[i * c + col] = s / L[i * m + i];
        }
    }
}

/* Backward Riccati pass. A: (T-1 or 1, n, n), B: (T-1 or 1, n, m), R: (T-1 or 1, m, m),
   Q: (T, n, n), q: (T, n) (= Q_t mu_t). Outputs P (T, n, n), p (T, n), K (T-1, m, n),
   k (T-1, m). work: 2 n n + 2 n m + m m + m (n + 1) doubles.
   Returns 0, or t + 1 when H_t is not positive definite. */
int occtrl_riccati(int T, int n, int m,
                   const double *A, int tvA, const double *B, int tvB,
                   const double *Q, const double *q, const double *R, int tvR,
                   double *P, double *p, double *K, double *k, double *work) {
    const int nn = n * n, nm = n * m, mm = m * m;
    double *PB = work, *H = PB + nm, *G = H + mm, *Acl = G + m * (n + 1), *M = Acl + nn;
    memcpy(P + (size_t)(T - 1) * nn, Q + (size_t)(T - 1) * nn, sizeof(double) * nn);
    memcpy(p + (size_t)(T - 1) * n, q + (size_t)(T - 1) * n, sizeof(double) * n);
    for (int t = T - 2; t >= 0; --t) {
        const double *At = A + (tvA ? (size_t)t * nn : 0), *Bt = B + (tvB ? (size_t)t * nm : 0);
        const double *Rt = R + (tvR ? (size_t)t * mm : 0);
        const double *Pn = P + (size_t)(t + 1) * nn, *pn = p + (size_t)(t + 1) * n;
        double *Pt = P + (size_t)t * nn, *pt = p + (size_t)t * n;
        double *Kt = K + (size_t)t * nm, *kt = k + (size_t)t * m;
        /* PB = Pn B */
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < m; ++j) {
                double s = 0.0;
                for (int l = 0; l < n; ++l) s += Pn[i * n + l] * Bt[l * m + j];
                PB[i * m + j] = s;
            }
        /* H = R + B' PB ; G = [PB' A | B' pn]  (m x (n+1)) */
        for (int i = 0; i < m; ++i) {
            for (int j = 0; j < m; ++j) {
                double s = Rt[i * m + j];
                for (int l = 0; l < n; ++l) s += Bt[l * m + i] * PB[l * m + j];
                H[i * m + j] = s;
            }
            for (int j = 0; j < n; ++j) {
                double s = 0.0;
                for (int l = 0; l < n; ++l) s += PB[l * m + i] * At[l * n + j];
                G[i * (n + 1) + j] = s;
            }
            double s = 0.0;
            for (int l = 0; l < n; ++l) s += Bt[l * m + i] * pn[l];
            G[i * (n + 1) + n] = s;
        }
        if (!chol(H, m)) return t + 1;
        chol_solve(H, m, G, n + 1);
        for (int i = 0; i < m; ++i) {
            for (int j = 0; j < n; ++j) Kt[i * n + j] = G[i * (n + 1) + j];
            kt[i] = G[i * (n + 1) + n];
        }
        /* Acl = A - B K */
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < n; ++j) {
                double s = At[i * n + j];
                for (int l = 0; l < m; ++l) s -= Bt[i * m + l] * Kt[l * n + j];
                Acl[i * n + j] = s;
            }
        /* M = Pn Acl ; P = Q + A' M (symmetrized) ; p = q + Acl' pn.
           Loops ordered i-l-j so that the innermost runs along contiguous rows. */
        for (int i = 0; i < n; ++i) {
            double *Mi = M + i * n;
            for (int j = 0; j < n; ++j) Mi[j] = 0.0;
            for (int l = 0; l < n; ++l) {
                const double a = Pn[i * n + l], *Al = Acl + l * n;
                for (int j = 0; j < n; ++j) Mi[j] += a * Al[j];
            }
        }
        const double *Qt = Q + (size_t)t * nn, *qt = q + (size_t)t * n;
        for (int i = 0; i < n; ++i) {
            double *Pi = Pt + i * n;
            for (int j = 0; j < n; ++j) Pi[j] = Qt[i * n + j];
            for (int l = 0; l < n; ++l) {
                const double a = At[l * n + i], *Ml = M + l * n;
                for (int j = 0; j < n; ++j) Pi[j] += a * Ml[j];
            }
        }
        for (int i = 0; i < n; ++i)
            for (int j = i + 1; j < n; ++j) {
                double s = 0.5 * (Pt[i * n + j] + Pt[j * n + i]);
                Pt[i * n + j] = s;
                Pt[j * n + i] = s;
            }
        for (int i = 0; i < n; ++i) {
            double s = qt[i];
            for (int l = 0; l < n; ++l) s += Acl[l * n + i] * pn[l];
            pt[i] = s;
        }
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
            double s = kt[i];
            for (int j = 0; j < n; ++j) s -= Kt[i * n + j] * xt[j];
            ut[i] = s;
        }
        for (int i = 0; i < n; ++i) {
            double s = 0.0;
            for (int j = 0; j < n; ++j) s += At[i * n + j] * xt[j];
            for (int j = 0; j < m; ++j) s += Bt[i * m + j] * ut[j];
            xn[i] = s;
        }
    }
}
"""

_CFLAGS = ["-O3", "-shared", "-fPIC"]
_lib: ctypes.CDLL | None = None
_lib_tried = False


def _cache_dir() -> Path:
    """``$OCCTRL_CACHE_DIR``, else ``$XDG_CACHE_HOME/occtrl/kernels`` (``~/.cache`` by default)."""
    if os.environ.get("OCCTRL_CACHE_DIR"):
        return Path(os.environ["OCCTRL_CACHE_DIR"])
    try:
        root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    except RuntimeError:  # no home directory
        root = Path(tempfile.gettempdir())
    return root / "occtrl" / "kernels"


def _load_kernel() -> ctypes.CDLL | None:
    """Compile (once per source version, cached on disk) and load the C kernel, or None."""
    global _lib, _lib_tried
    if _lib_tried:
        return _lib
    _lib_tried = True
    if os.environ.get("OCCTRL_NO_KERNEL"):
        return None
    digest = hashlib.sha256((_C_SOURCE + sys.platform + " ".join(_CFLAGS)).encode()).hexdigest()[:16]
    suffix = ".dll" if sys.platform == "win32" else ".so"
    try:
        cache = _cache_dir()
        cache.mkdir(parents=True, exist_ok=True)
        lib_path = cache / f"riccati_{digest}{suffix}"
        if not lib_path.exists():
            cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
            if cc is None:
                return None
            with tempfile.TemporaryDirectory(dir=cache) as tmp:
                src = Path(tmp) / "riccati.c"
                src.write_text(_C_SOURCE)
                out = Path(tmp) / ("riccati" + suffix)
                subprocess.run(
                    [cc, *_CFLAGS, "-o", str(out), str(src), "-lm"],
                    check=True,
                    capture_output=True,
                    timeout=60,
                )
                os.replace(out, lib_path)  # atomic: concurrent processes may race here
        lib = ctypes.CDLL(str(lib_path))
    except (OSError, subprocess.SubprocessError):  # no writable cache, no compiler: numpy loop
        return None
    dptr = ctypes.c_void_p  # arrays are passed as raw addresses (a.ctypes.data): cheapest call
    i = ctypes.c_int
    lib.occtrl_riccati.restype = ctypes.c_int
    lib.occtrl_riccati.argtypes = [i, i, i, dptr, i, dptr, i, dptr, dptr, dptr, i, dptr, dptr, dptr, dptr, dptr]
    lib.occtrl_rollout.restype = None
    lib.occtrl_rollout.argtypes = [i, i, i, dptr, i, dptr, i, dptr, dptr, dptr, dptr]
    _lib = lib
    return _lib


def kernel_available() -> bool:
    """True when the compiled Riccati kernel is in use (else the numpy loop)."""
    return _load_kernel() is not None


def riccati(
    A: np.ndarray,
    B: np.ndarray,
    Q: np.ndarray,
    q: np.ndarray,
    R: np.ndarray,
    backend: str = "auto",
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Backward Riccati pass of the tracking problem (eq. 53-57).

    Args:
        A: (n, n) or (T-1, n, n).
        B: (n, m) or (T-1, n, m).
        Q: state precisions (T, n, n), symmetric PSD.
        q: linear terms ``Q_t mu_t`` (T, n).
        R: control weights (m, m) or (T-1, m, m), positive definite.
        backend: ``"auto"`` (C kernel when available), ``"c"`` or ``"numpy"``.

    Returns:
        ``P`` (T, n, n), ``p`` (T, n), ``K`` (T-1, m, n), ``k`` (T-1, m).

    Raises:
        InputError: if ``R_t + B' P_{t+1} B`` is not positive definite at some step.
    """
    T, n = q.shape
    m = B.shape[-1]
    lib = _load_kernel() if backend in ("auto", "c") else None
    if backend == "c" and lib is None:
        raise InputError("backend='c': the compiled Riccati kernel is not available (no C compiler?)")
    if lib is None:
        return _riccati_numpy(A, B, Q, q, R)
    tvA, tvB, tvR = int(A.ndim == 3), int(B.ndim == 3), int(R.ndim == 3)
    # inputs packed in one array, outputs and workspace in another: two address look-ups
    # (each costs about as much as a few steps of the recursion)
    parts = [A[: T - 1] if tvA else A, B[: T - 1] if tvB else B, Q, q, R[: T - 1] if tvR else R]
    inp = np.concatenate([np.ravel(a) for a in parts])
    io = [0]
    for a in parts:
        io.append(io[-1] + a.size)
    offs = [0, T * n * n]
    offs += [offs[1] + T * n, offs[1] + T * n + (T - 1) * m * n]
    offs += [offs[3] + (T - 1) * m, offs[3] + (T - 1) * m + 2 * n * n + 2 * n * m + m * m + m * (n + 1)]
    buf = np.empty(offs[5])
    ib, ob = inp.ctypes.data, buf.ctypes.data
    i = [ib + 8 * off for off in io[:5]]
    o = [ob + 8 * off for off in offs[:5]]
    status = lib.occtrl_riccati(T, n, m, i[0], tvA, i[1], tvB, i[2], i[3], i[4], tvR, o[0], o[1], o[2], o[3], o[4])
    P = buf[offs[0] : offs[1]].reshape(T, n, n)
    p = buf[offs[1] : offs[2]].reshape(T, n)
    K = buf[offs[2] : offs[3]].reshape(T - 1, m, n)
    k = buf[offs[3] : offs[4]].reshape(T - 1, m)
    if status:
        raise InputError(f"Riccati pass: R + B' P B is not positive definite at step {status - 1}")
    return P, p, K, k


def _riccati_numpy(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, q: np.ndarray, R: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    T, n = q.shape
    m = B.shape[-1]
    P = np.empty((T, n, n))
    p = np.empty((T, n))
    K = np.empty((T - 1, m, n))
    k = np.empty((T - 1, m))
    P[-1], p[-1] = Q[-1], q[-1]
    tvA, tvB, tvR = A.ndim == 3, B.ndim == 3, R.ndim == 3
    for t in range(T - 2, -1, -1):
        At = A[t] if tvA else A
        Bt = B[t] if tvB else B
        Rt = R[t] if tvR else R
        PB = P[t + 1] @ Bt
        H = Rt + Bt.T @ PB
        try:
            L = np.linalg.cholesky(H)
        except np.linalg.LinAlgError:
            raise InputError(f"Riccati pass: R + B' P B is not positive definite at step {t}") from None
        G = np.linalg.solve(L.T, np.linalg.solve(L, np.column_stack((PB.T @ At, Bt.T @ p[t + 1]))))
        K[t], k[t] = G[:, :n], G[:, n]
        Acl = At - Bt @ K[t]
        Pt = Q[t] + At.T @ (P[t + 1] @ Acl)
        P[t] = 0.5 * (Pt + Pt.T)
        p[t] = q[t] + Acl.T @ p[t + 1]
    return P, p, K, k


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
    T = K.shape[0] + 1
    m, n = K.shape[1:]
    if x0.ndim == 2:  # many starts: vectorize over them, loop over time
        N = x0.shape[0]
        x = np.empty((N, T, n))
        u = np.empty((N, T - 1, m))
        x[:, 0] = x0
        for t in range(T - 1):
            At = A[t] if A.ndim == 3 else A
            Bt = B[t] if B.ndim == 3 else B
            u[:, t] = k[t] - x[:, t] @ K[t].T
            x[:, t + 1] = x[:, t] @ At.T + u[:, t] @ Bt.T
        return x, u
    lib = _load_kernel() if backend in ("auto", "c") else None
    if lib is None:
        x = np.empty((T, n))
        u = np.empty((T - 1, m))
        x[0] = x0
        for t in range(T - 1):
            At = A[t] if A.ndim == 3 else A
            Bt = B[t] if B.ndim == 3 else B
            u[t] = k[t] - K[t] @ x[t]
            x[t + 1] = At @ x[t] + Bt @ u[t]
        return x, u
    tvA, tvB = int(A.ndim == 3), int(B.ndim == 3)
    parts = [A[: T - 1] if tvA else A, B[: T - 1] if tvB else B, K, k]
    inp = np.concatenate([np.ravel(a) for a in parts])
    io = [0]
    for a in parts:
        io.append(io[-1] + a.size)
    buf = np.empty(T * n + (T - 1) * m)
    buf[:n] = x0
    ib, ob = inp.ctypes.data, buf.ctypes.data
    i = [ib + 8 * off for off in io[:4]]
    lib.occtrl_rollout(T, n, m, i[0], tvA, i[1], tvB, i[2], i[3], ob, ob + 8 * T * n)
    return buf[: T * n].reshape(T, n), buf[T * n :].reshape(T - 1, m)
