"""The active-set loop of :class:`~occtrl.qp.equality_box_qp.EqualityBoxQP` in C.

One call of the numpy loop costs some 35 numpy calls of a microsecond each on arrays of a
few dozen entries (an IK step's QP: 38 variables, 20 rows), far more than its arithmetic.
The same loop is written here in C, compiled and cached by :mod:`occtrl._kernel`: the
caller computes the two products that BLAS does best (``E H^-1`` and ``E H^-1 E'``) and the
kernel does the rest in one call, the warm start's retry from the empty working set included.
It follows the numpy loop step by step (same working-set rules, tolerances and checks);
its Cholesky factorizations are unblocked, so the numbers agree with LAPACK's to rounding
(the self-test compares them), not bit for bit. The numpy loop stays the fallback.
"""

from __future__ import annotations

import ctypes

import numpy as np

C_SOURCE = r"""
#include <math.h>
#include <string.h>

typedef struct {
    int n, m, max_iter, well;   /* well: cond(H) < 1e8, no stationarity check */
    double tol;
    const double *H, *Hinv, *E, *HEt, *S0, *g, *f, *lb, *ub;   /* HEt = E H^-1 (m x n), S0 = E H^-1 E' */
    signed char *side;          /* working set: -1 lower, +1 upper, 0 free (in/out) */
    double *x;                  /* out (n) */
    double *work;               /* 3 N^2 + 7 N + 3 n doubles, N = m + n */
    int *iwork;                 /* m + n ints */
    signed char *backup;        /* n */
    int iterations;             /* out */
} box_args;

/* Cholesky S = L L' (lower, row-major r x r, in place). 0 on success, -1 when a pivot is
   not positive (as LAPACK dpotrf's info > 0). */
static int chol(double *L, int r) {
    for (int j = 0; j < r; ++j) {
        double d = L[j * r + j];
        for (int k = 0; k < j; ++k) d -= L[j * r + k] * L[j * r + k];
        if (!(d > 0.0)) return -1;
        d = sqrt(d);
        L[j * r + j] = d;
        for (int i = j + 1; i < r; ++i) {
            double s = L[i * r + j];
            for (int k = 0; k < j; ++k) s -= L[i * r + k] * L[j * r + k];
            L[i * r + j] = s / d;
        }
    }
    return 0;
}

/* Solve L L' y = b in place (L lower, leading r x r block of a matrix with row stride ld). */
static void chol_solve(const double *L, int r, int ld, double *y) {
    for (int i = 0; i < r; ++i) {
        double s = y[i];
        for (int k = 0; k < i; ++k) s -= L[i * ld + k] * y[k];
        y[i] = s / L[i * ld + i];
    }
    for (int i = r - 1; i >= 0; --i) {
        double s = y[i];
        for (int k = i + 1; k < r; ++k) s -= L[k * ld + i] * y[k];
        y[i] = s / L[i * ld + i];
    }
}

/* A solution of S lam = rhs for a singular PSD S by pivoted Cholesky (LAPACK dpstrf's rule:
   stop when the largest remaining pivot is <= r eps max diag S): the independent rows are
   solved, the dependent ones get zero multipliers. W: r * r work, piv: r ints, t: r. */
static void pinv_solve(const double *S, int r, const double *rhs, double *lam, double *W, int *piv, double *t) {
    memcpy(W, S, sizeof(double) * r * r);
    double dmax = 0.0;
    for (int i = 0; i < r; ++i) { piv[i] = i; if (S[i * r + i] > dmax) dmax = S[i * r + i]; }
    const double tol = r * 1.1102230246251565e-16 * dmax;  /* LAPACK's eps (dlamch E) */
    int rank = r;
    for (int j = 0; j < r; ++j) {
        int p = j;
        for (int i = j + 1; i < r; ++i) if (W[i * r + i] > W[p * r + p]) p = i;
        if (!(W[p * r + p] > tol)) { rank = j; break; }
        if (p != j) {  /* symmetric swap of rows and columns j, p */
            for (int k = 0; k < r; ++k) { double a = W[j * r + k]; W[j * r + k] = W[p * r + k]; W[p * r + k] = a; }
            for (int k = 0; k < r; ++k) { double a = W[k * r + j]; W[k * r + j] = W[k * r + p]; W[k * r + p] = a; }
            int a = piv[j]; piv[j] = piv[p]; piv[p] = a;
        }
        const double d = sqrt(W[j * r + j]);
        W[j * r + j] = d;
        for (int i = j + 1; i < r; ++i) W[i * r + j] /= d;
        for (int i = j + 1; i < r; ++i)  /* Schur complement update (lower triangle and diagonal) */
            for (int k = j + 1; k <= i; ++k) { W[i * r + k] -= W[i * r + j] * W[k * r + j]; W[k * r + i] = W[i * r + k]; }
    }
    for (int i = 0; i < r; ++i) lam[i] = 0.0;
    for (int i = 0; i < rank; ++i) t[i] = rhs[piv[i]];
    chol_solve(W, rank, r, t);
    for (int i = 0; i < rank; ++i) lam[piv[i]] = t[i];
}

static double maxabs(const double *a, int k) {
    double s = 0.0;
    for (int i = 0; i < k; ++i) { double v = fabs(a[i]); if (v > s || v != v) s = v; }
    return s;
}

/* Fix the single most violated variable at its bound (at x). */
static void add_worst(const double *x, const double *lb, const double *ub, signed char *side, int n) {
    int i = 0, j = 0;
    for (int p = 1; p < n; ++p) {
        if (lb[p] - x[p] > lb[i] - x[i]) i = p;
        if (x[p] - ub[p] > x[j] - ub[j]) j = p;
    }
    if (lb[i] - x[i] >= x[j] - ub[j]) side[i] = -1; else side[j] = 1;
}

/* x += H^-1 M' l for M = [E; I_B] */
static void add_HMt(const box_args *a, int k, const int *B, const double *l, double *x) {
    const int n = a->n, m = a->m;
    for (int i = 0; i < m; ++i) { const double v = l[i]; const double *h = a->HEt + i * n; for (int p = 0; p < n; ++p) x[p] += h[p] * v; }
    for (int b = 0; b < k; ++b) { const double v = l[m + b]; const double *h = a->Hinv + B[b] * n; for (int p = 0; p < n; ++p) x[p] += h[p] * v; }
}

/* EqualityBoxQP._equality_step: (x, lam) of the working set's equality QP, S lam = rhs by
   Cholesky, refined once when the rows miss; when they still miss, by the rank-revealing
   solve. 1 on success, 0 when the rows cannot hold to ftol. work: 2 R^2 + 4 R doubles,
   2 R ints after them. */
static int equality_step(const box_args *a, const double *S, int R, int k, const int *B, const double *rhs,
                         const double *u, double ftol, double *lam, double *work) {
    const int n = a->n, m = a->m;
    double *L = work, *r = L + R * R, *dlam = r + R, *t = dlam + R, *W = t + R;
    int *piv = (int *)(W + R * R);
    double *x = a->x;
    memcpy(L, S, sizeof(double) * R * R);
    int pivoted = chol(L, R) != 0;  /* singular: dependent rows (consistent when the QP is feasible) */
    for (;;) {
        if (pivoted) pinv_solve(S, R, rhs, lam, W, piv, t);
        else { memcpy(lam, rhs, sizeof(double) * R); chol_solve(L, R, R, lam); }
        for (int p = 0; p < n; ++p) x[p] = -u[p];
        add_HMt(a, k, B, lam, x);
        for (int i = 0; i < R; ++i) {  /* r = rhs - S lam */
            double s = rhs[i];
            for (int j = 0; j < R; ++j) s -= S[i * R + j] * lam[j];
            r[i] = s;
        }
        if (!(maxabs(r, R) > 0.1 * ftol)) return 1;
        if (pivoted) pinv_solve(S, R, r, dlam, W, piv, t);  /* iterative refinement */
        else { memcpy(dlam, r, sizeof(double) * R); chol_solve(L, R, R, dlam); }
        add_HMt(a, k, B, dlam, x);
        for (int i = 0; i < R; ++i) lam[i] += dlam[i];
        double miss = 0.0;  /* the rows: |rhs - M (x + u)| */
        for (int i = 0; i < m; ++i) {
            double s = rhs[i];
            for (int p = 0; p < n; ++p) s -= a->E[i * n + p] * (x[p] + u[p]);
            s = fabs(s);
            if (s > miss || s != s) miss = s;
        }
        for (int b = 0; b < k; ++b) { double s = fabs(rhs[m + b] - (x[B[b]] + u[B[b]])); if (s > miss || s != s) miss = s; }
        if (miss <= ftol) return 1;
        if (pivoted) return 0;
        pivoted = 1;
    }
}

/* One run of the primal-dual active set from a->side. 1: x is the optimum, 0: declined. */
static int run(box_args *a) {
    const int n = a->n, m = a->m, N = m + n;
    const double tol = a->tol;
    const double *Hinv = a->Hinv, *E = a->E, *HEt = a->HEt, *lb = a->lb, *ub = a->ub;
    signed char *side = a->side;
    double *x = a->x;
    double *S = a->work, *lam = S + N * N, *rhs = lam + N, *fu = rhs + N, *u = fu + m, *xprev = u + n, *y = xprev + n;
    double *work = y + n;  /* equality_step's: 2 N^2 + 4 N doubles, then 2 N ints */
    int *B = a->iwork;
    int have_backup = 0;
    for (int i = 0; i < n; ++i) {  /* u = H^-1 g */
        double s = 0.0;
        for (int k = 0; k < n; ++k) s += Hinv[i * n + k] * a->g[k];
        u[i] = s;
    }
    double fmax = 0.0;
    for (int i = 0; i < m; ++i) {
        double s = a->f[i];
        for (int k = 0; k < n; ++k) s += E[i * n + k] * u[k];
        fu[i] = s;
        double v = fabs(a->f[i]);
        if (v > fmax || v != v) fmax = v;
    }
    const double ftol = tol * (1.0 + fmax);
    memset(xprev, 0, sizeof(double) * n);
    for (int it = 1; it <= a->max_iter; ++it) {
        a->iterations = it;
        int k = 0, freed = 0;
        for (int i = 0; i < n; ++i) if (side[i]) B[k++] = i;
        for (int b = 0; b < k; ++b) {
            const double fb = side[B[b]] < 0 ? lb[B[b]] : ub[B[b]];
            if (!isfinite(fb)) { side[B[b]] = 0; freed = 1; }  /* a bound that disappeared */
            rhs[m + b] = fb + u[B[b]];
        }
        if (freed) continue;
        const int R = m + k;
        memcpy(rhs, fu, sizeof(double) * m);
        /* S = M H^-1 M' for M = [E; I_B] */
        for (int i = 0; i < m; ++i) {
            for (int j = 0; j < m; ++j) S[i * R + j] = a->S0[i * m + j];
            for (int b = 0; b < k; ++b) S[i * R + m + b] = S[(m + b) * R + i] = HEt[i * n + B[b]];
        }
        for (int p = 0; p < k; ++p)
            for (int b = 0; b < k; ++b) S[(m + p) * R + m + b] = Hinv[B[p] * n + B[b]];
        if (R == 0) {  /* no row: the unconstrained minimiser */
            for (int p = 0; p < n; ++p) x[p] = -u[p];
        } else if (!equality_step(a, S, R, k, B, rhs, u, ftol, lam, work)) {
            if (!have_backup) return 0;  /* infeasible rows: let a general solver decide */
            memcpy(side, a->backup, n);  /* too many bounds at once: one at a time */
            have_backup = 0;
            add_worst(xprev, lb, ub, side, n);
            continue;
        }
        for (int p = 0; p < n; ++p) if (!isfinite(x[p])) return 0;
        /* primal-dual active-set update: fix the free variables outside their bounds, release
           the fixed ones whose multiplier has the wrong sign, both at once */
        int changed = 0;
        for (int p = 0; p < n; ++p) if (lb[p] - x[p] > tol || x[p] - ub[p] > tol) { changed = 1; break; }
        int released = 0;
        for (int b = 0; b < k; ++b) if (side[B[b]] * lam[m + b] > tol) released = 1;
        if (changed || released) {
            memcpy(a->backup, side, n);
            for (int b = 0; b < k; ++b) if (side[B[b]] * lam[m + b] > tol) a->backup[B[b]] = 0;
            memcpy(xprev, x, sizeof(double) * n);
            have_backup = 1;
            memcpy(side, a->backup, n);
            if (changed)
                for (int p = 0; p < n; ++p) {
                    if (x[p] < lb[p] - tol) side[p] = -1;
                    else if (x[p] > ub[p] + tol) side[p] = 1;
                }
            continue;
        }
        if (a->well) return 1;
        /* stationarity H x + g = M' lam: H^-1 loses digits when H is ill-conditioned */
        double gmax = maxabs(a->g, n), worst = 0.0;
        for (int p = 0; p < n; ++p) {
            double s = a->g[p];
            for (int q = 0; q < n; ++q) s += a->H[p * n + q] * x[q];
            for (int i = 0; i < m; ++i) s -= E[i * n + p] * lam[i];
            y[p] = s;
        }
        for (int b = 0; b < k; ++b) y[B[b]] -= lam[m + b];
        worst = maxabs(y, n);
        return worst > 1e-8 * (1.0 + gmax) || worst != worst ? 0 : 1;
    }
    return 0;
}

/* EqualityBoxQP.solve: a warm start that fails is retried once from the empty working set;
   a failure leaves the set empty. On success x is clipped into [lb, ub] (it is within tol).
   Returns 1 (x is the optimum) or 0 (declined). */
int occtrl_box_solve(box_args *a) {
    int warm = 0;
    for (int i = 0; i < a->n; ++i) if (a->side[i]) { warm = 1; break; }
    int ok = run(a);
    if (!ok && warm) { memset(a->side, 0, a->n); ok = run(a); }
    if (!ok) { memset(a->side, 0, a->n); return 0; }
    for (int p = 0; p < a->n; ++p) {
        if (a->x[p] < a->lb[p]) a->x[p] = a->lb[p];
        if (a->x[p] > a->ub[p]) a->x[p] = a->ub[p];
    }
    return 1;
}
"""


class BoxArgs(ctypes.Structure):
    """The kernel's argument block (the C ``box_args``): written once per size, the arrays
    it points to are the solver's own buffers."""

    _fields_ = [
        ("n", ctypes.c_int), ("m", ctypes.c_int), ("max_iter", ctypes.c_int), ("well", ctypes.c_int),
        ("tol", ctypes.c_double),
        *[(name, ctypes.c_void_p) for name in ("H", "Hinv", "E", "HEt", "S0", "g", "f", "lb", "ub", "side", "x", "work", "iwork", "backup")],
        ("iterations", ctypes.c_int),
    ]  # fmt: skip


def declare(lib: ctypes.CDLL) -> None:
    lib.occtrl_box_solve.restype = ctypes.c_int
    lib.occtrl_box_solve.argtypes = [ctypes.c_void_p]  # the address of a BoxArgs: the cheapest call


def problem(rng: np.random.Generator, family: int) -> tuple[np.ndarray, ...]:
    """A random QP of 9 variables of one of four families: generic with active bounds (0),
    dependent rows (1: the rank-revealing solve), many rows in a tight box (2: multi-bound
    additions that must be undone), an ill-conditioned H whose small directions the rows do
    not touch (3: the stationarity check)."""
    n = 9
    M = rng.standard_normal((n, n))
    H, g = M @ M.T + 0.1 * np.eye(n), 2 * rng.standard_normal(n)
    E, box = rng.standard_normal((6 if family == 2 else 4, n)), 0.12 if family == 2 else 0.3
    if family == 1:
        E = np.vstack([E, E[0] + E[1]])
    if family == 2:
        g *= 2.5
    if family == 3:
        H = np.zeros((n, n))
        H[:3, :3], H[3:, 3:] = 1e-10 * np.eye(3), M[3:, 3:] @ M[3:, 3:].T + 0.1 * np.eye(n - 3)
        E[:, :3], g[:3] = 0.0, 0.0
    f = E @ rng.uniform(-0.1, 0.1, n)
    return H, g, E, f, np.full(n, -box), np.full(n, box)
