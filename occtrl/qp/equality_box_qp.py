"""A small exact QP for the pinned route of a hierarchy: equalities and box bounds only."""

from __future__ import annotations

import ctypes
import math

import numpy as np
from scipy.linalg import lapack

from .. import _kernel
from ..exceptions import InputError
from . import _equality_box_kernel as _k

# the C reductions themselves (ndarray.max/.any go through Python wrappers: 2x slower here)
_max = np.maximum.reduce
_any = np.logical_or.reduce


class EqualityBoxQP:
    """``min 1/2 x'Hx + g'x  s.t.  E x = f,  lb <= x <= ub`` by a primal active set on the
    bounds, warm-started from the previous call's active set.

    The equalities are always active and the bounds in the working set are added to them as
    rows ``x_i = bound``; each iteration solves that equality-constrained QP by its Schur
    complement ``S = M H^-1 M'`` (``H^-1`` cached while H is unchanged: a hierarchy's last level
    is often a constant posture, so a step costs products and one small Cholesky), with one
    step of iterative refinement when the rows miss (H may leave some directions to a small
    damping alone), fixes the variables that leave their bounds, releases the bounds whose
    multiplier has the wrong sign, and stops at a point that satisfies the KKT conditions:
    the exact optimum of the convex QP. Typical IK steps need one iteration. A singular S
    (dependent rows: pinned levels and fixed variables that overlap) is solved in least
    squares, and kept when the rows then hold (they do whenever the QP is feasible). The
    answer is returned only after its KKT conditions are checked (rows, bounds, multiplier
    signs, and stationarity to 1e-8 relative when cond(H) > 1e8). It gives up (returns None) when H is not positive
    definite, when the rows still miss by more than ``tol`` (infeasible rows), when H^-1 is
    too ill-conditioned for stationarity, or after ``max_iter`` iterations; the caller then
    uses a general solver. LAPACK is called
    directly (``dposv``/``dpotrs``): numpy's ``solve`` costs 5 times more on these systems.
    The loop itself runs in C when the compiled kernel is available
    (:mod:`occtrl.qp._equality_box_kernel`: the same steps; numpy costs some 35 calls of a
    microsecond per solve), the products ``E H^-1`` and ``E H^-1 E'`` in BLAS before it (a
    diagonal H, a posture level's, by a scaling). The answer lies within ``[lb, ub]`` exactly.

    Args:
        n: number of variables.
        max_iter: bound on the active-set iterations per call.
        tol: primal and dual tolerance of the KKT check (units of x and of the gradient).
        backend: ``"auto"`` (the C loop when it is available), ``"c"`` (raise
            :class:`~occtrl.exceptions.InputError` when it is not) or ``"numpy"``.
    """

    def __init__(self, n: int, max_iter: int = 10, tol: float = 1e-9, backend: str = "auto") -> None:
        if backend not in ("auto", "c", "numpy"):
            raise InputError(f"EqualityBoxQP: backend must be 'auto', 'c' or 'numpy', got {backend!r}")
        self.n = n
        self.max_iter = max_iter
        self.tol = tol
        self.side = np.zeros(n, dtype=np.int8)  # working set: -1 at lower bound, +1 at upper, 0 free
        self.iterations = 0
        self._key = None
        self._Hinv: np.ndarray | None = None
        self._dinv: np.ndarray | None = None  # diag(H^-1) when H is diagonal
        self._well = False
        self._eye = np.eye(n)
        self._B: np.ndarray | None = None  # the working set the row buffers hold
        self._M = self._HM = self._rhs = np.zeros(0)
        self._lib = None if backend == "numpy" else _kernel_lib()
        if backend == "c" and self._lib is None:
            raise InputError("EqualityBoxQP: backend='c' but the compiled kernel is not available (see the KernelWarning)")
        self._c: _CBuffers | None = None

    def reset(self) -> None:
        """Forget the working set (the next call starts with every variable free)."""
        self.side[:] = 0

    def _inverse(self, H: np.ndarray, H_key) -> np.ndarray | None:
        """``H^-1`` (cached while H is unchanged), None if H is not positive definite."""
        key = H.tobytes() if H_key is None else H_key
        if key == self._key:
            return self._Hinv
        c, info = lapack.dpotrf(H, lower=1)
        if info != 0:
            return None
        rcond, _ = lapack.dpocon(c, np.abs(H).sum(axis=0).max(), uplo="L")
        Hinv, info = lapack.dpotri(c, lower=1)
        if info != 0:
            return None
        self._Hinv = np.tril(Hinv) + np.tril(Hinv, -1).T  # dpotri fills the lower triangle only
        self._key = key
        # cond(H) < 1e8: H^-1 keeps 8 digits and the stationarity check can be skipped
        self._well = rcond > 1e-8
        d = np.diag(H)
        self._dinv = 1.0 / d if np.count_nonzero(H) == np.count_nonzero(d) else None
        self._B = None  # the cached columns of H^-1 are stale
        if self._c is not None:
            self._c.set_hessian(H, self._Hinv, self._well)
        return self._Hinv

    def _add_worst(self, x: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> None:
        """Fix the single most violated variable at its bound."""
        lo, hi = lb - x, x - ub
        i, j = int(lo.argmax()), int(hi.argmax())
        if lo[i] >= hi[j]:
            self.side[i] = -1
        else:
            self.side[j] = 1

    @staticmethod
    def _pinv_solve(S: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        """A solution of ``S lam = rhs`` for a singular positive semi-definite S, by
        LAPACK's rank-revealing (pivoted) Cholesky ``dpstrf``: the independent rows are
        solved, the dependent ones get zero multipliers. Exact when the rows are consistent,
        which the residual check after it decides."""
        c, piv, r, _ = lapack.dpstrf(S, lower=1)
        p = piv[: r] - 1
        lam = np.zeros(S.shape[0])
        if r:
            lam[p] = lapack.dpotrs(c[:r, :r], rhs[p], lower=1)[0]
        return lam

    def _equality_step(self, M, HM, rhs, u, ftol) -> tuple[np.ndarray, np.ndarray] | None:
        """``(x, lam)`` of the equality-constrained QP on the rows ``M x = rhs - M u`` (the
        working set): ``S lam = rhs`` with ``S = M H^-1 M'``, ``x = H^-1 M' lam - u``, by
        Cholesky, refined once when the rows miss; when they still miss (a numerically
        singular S can pass Cholesky with a tiny pivot), by the rank-revealing solve; None
        when the rows cannot hold (to ``ftol``)."""
        S = M @ HM
        c, lam, info = lapack.dposv(S, rhs, lower=1)
        pivoted = info != 0  # singular: dependent rows (consistent when the QP is feasible)
        while True:
            if pivoted:
                lam = self._pinv_solve(S, rhs)
            x = HM @ lam
            x -= u
            r = rhs - S @ lam  # = fa - M x (M x = S lam - M u), on the small system
            if not _max(np.abs(r)) > 0.1 * ftol:
                return x, lam
            dlam = self._pinv_solve(S, r) if pivoted else lapack.dpotrs(c, r, lower=1)[0]  # iterative refinement
            x += HM @ dlam
            lam += dlam
            if _max(np.abs(rhs - M @ (x + u))) <= ftol:
                return x, lam
            if pivoted:
                return None
            pivoted = True

    def _rows(self, B: np.ndarray, E: np.ndarray, HE: np.ndarray, Hinv: np.ndarray) -> None:
        """Buffers ``M = [E; I_B]``, ``HM = H^-1 M'`` for the working set B (the I_B rows and
        H^-1 columns are rewritten only when B changes)."""
        m, k = E.shape[0], B.size
        if self._B is None or self._M.shape[0] != m + k or B.tobytes() != self._B.tobytes():
            self._M = np.zeros((m + k, self.n))
            self._M[m:] = self._eye[B]
            self._HM = np.empty((self.n, m + k))
            self._HM[:, m:] = Hinv[:, B]
            self._rhs = np.empty(m + k)
            self._B = B.copy()
        self._M[:m] = E
        self._HM[:, :m] = HE

    def solve(self, H: np.ndarray, g: np.ndarray, E: np.ndarray, f: np.ndarray, lb: np.ndarray, ub: np.ndarray,
              H_key=None) -> np.ndarray | None:  # fmt: skip
        """The optimum x (n,), or None (see the class docstring). The arrays are not modified.

        ``H_key``: any hashable that changes when H does (the caller's version of it), to skip
        comparing H itself. A warm start that fails is retried once from the empty working
        set (a stale working set must not stick), and a failure leaves the set empty."""
        if self._lib is not None:
            return self._solve_c(H, g, E, f, lb, ub, H_key)
        warm = self.side.nonzero()[0].size > 0
        x = self._solve(H, g, E, f, lb, ub, H_key)
        if x is None and warm:
            self.side[:] = 0
            x = self._solve(H, g, E, f, lb, ub, H_key)
        if x is None:
            self.side[:] = 0
            return None
        return np.minimum(np.maximum(x, lb, out=x), ub, out=x)  # within tol: make them exact

    def _solve_c(self, H, g, E, f, lb, ub, H_key) -> np.ndarray | None:
        """:meth:`solve` by the C loop: the inputs copied into the kernel's buffers, the two
        products by BLAS, one call."""
        c = self._c
        m = E.shape[0]
        if c is None or c.m != m:
            c = self._c = _CBuffers(self, m)
            self._key = None  # the new buffers need H
        if self._inverse(H, H_key) is None:
            self.side[:] = 0
            return None
        c.E[...] = E
        if self._dinv is not None:
            np.multiply(c.E, self._dinv, out=c.HEt)
        else:
            np.matmul(c.E, self._Hinv, out=c.HEt)
        np.matmul(c.HEt, c.Et, out=c.S0)
        c.g[...] = g
        c.f[...] = f
        c.lb[...] = lb
        c.ub[...] = ub
        ok = self._lib.occtrl_box_solve(c.address)
        self.iterations = c.args.iterations
        return c.x.copy() if ok else None

    def _solve(self, H, g, E, f, lb, ub, H_key) -> np.ndarray | None:
        side, tol = self.side, self.tol
        Hinv = self._inverse(H, H_key)
        if Hinv is None:
            return None
        m = E.shape[0]
        u = Hinv @ g
        HE = (E @ Hinv).T  # H^-1 E' (H^-1 symmetric; a transposed right operand is slower)
        fu = f + E @ u
        ftol = tol * (1.0 + (_max(np.abs(f)) if m else 0.0))
        backup: np.ndarray | None = None  # the working set before a multi-bound addition
        x_prev = np.zeros(self.n)  # the iterate that addition came from
        for it in range(1, self.max_iter + 1):
            self.iterations = it
            B = side.nonzero()[0]
            if B.size:  # the working set's bounds as rows x_B = bound
                sB = side[B]
                fB = np.where(sB < 0, lb[B], ub[B])
                if not math.isfinite(fB.sum()):  # a bound that disappeared frees its variable
                    side[B[~np.isfinite(fB)]] = 0
                    continue
                self._rows(B, E, HE, Hinv)
                M, HM, rhs = self._M, self._HM, self._rhs
                rhs[:m] = fu
                np.add(fB, u[B], out=rhs[m:])
            else:
                M, HM, rhs = E, HE, fu
            if M.shape[0] == 0:  # no row: the unconstrained minimiser
                x, lam = -u, rhs
            else:
                sol = self._equality_step(M, HM, rhs, u, ftol)
                if sol is None:
                    if backup is None:
                        return None  # infeasible rows: let a general solver decide
                    side[:], backup = backup, None  # too many bounds at once: one at a time
                    self._add_worst(x_prev, lb, ub)
                    continue
                x, lam = sol
            if not math.isfinite(x.sum()):
                return None
            # primal-dual active-set update (Hintermueller, Ito & Kunisch 2002, "The primal-dual
            # active set strategy as a semismooth Newton method", SIAM J. Optim. 13(3)): fix the
            # free variables outside their bounds and release the fixed ones whose multiplier
            # z_B = -lam_B has the wrong sign (>= 0 at an upper bound, <= 0 at a lower one),
            # both at once; no change means the KKT conditions hold
            changed = _max(np.maximum(lb - x, x - ub)) > tol
            if changed:
                out_lo, out_hi = x < lb - tol, x > ub + tol
            if B.size:
                signed = sB * lam[m:]
                if _max(signed) > tol:
                    side[B[signed > tol]] = 0
                    if not changed:
                        out_lo = out_hi = None
                    changed = True
            if changed:
                backup, x_prev = side.copy(), x.copy()
                if out_lo is not None:
                    side[out_lo], side[out_hi] = -1, 1
                continue
            if self._well:
                return x
            # stationarity H x + g = M' lam: H^-1 loses digits when H is ill-conditioned
            res = H @ x + g
            if M.shape[0]:
                res -= M.T @ lam
            if _max(np.abs(res)) > 1e-8 * (1.0 + _max(np.abs(g))):
                return None
            return x
        return None


class _CBuffers:
    """The C loop's buffers for m rows (their addresses are written once into the argument
    block: a call passes one address)."""

    def __init__(self, qp: EqualityBoxQP, m: int) -> None:
        n, N = qp.n, m + qp.n
        self.m = m
        self.E, self.HEt, self.S0 = np.zeros((m, n)), np.zeros((m, n)), np.zeros((m, m))
        self.Et = self.E.T
        self.H, self.Hinv = np.zeros((n, n)), np.zeros((n, n))
        self.g, self.f, self.lb, self.ub, self.x = np.zeros(n), np.zeros(m), np.zeros(n), np.zeros(n), np.zeros(n)
        self.work, self.iwork, self.backup = np.zeros(3 * N * N + 7 * N + 3 * n), np.zeros(N, dtype=np.intc), np.zeros(n, dtype=np.int8)
        self.side = qp.side
        a = self.args = _k.BoxArgs(n=n, m=m, max_iter=qp.max_iter, well=0, tol=qp.tol)
        for name in ("H", "Hinv", "E", "HEt", "S0", "g", "f", "lb", "ub", "side", "x", "work", "iwork", "backup"):
            setattr(a, name, getattr(self, name).ctypes.data)
        self.address = ctypes.addressof(a)

    def set_hessian(self, H: np.ndarray, Hinv: np.ndarray, well: bool) -> None:
        self.H[...] = H
        self.Hinv[...] = Hinv
        self.args.well = int(well)


def _self_test(lib: ctypes.CDLL) -> bool:
    """The C loop against the numpy loop on the four families of :func:`occtrl.qp._equality_box_kernel.problem`, cold and
    warm, from a stale working set, with rows out of the box (a wrong or stale build fails):
    the same answers or the same refusals, the same working sets, answers within the box."""
    rng = np.random.default_rng(3)
    A, inf = rng.standard_normal((4, 9)), np.full(9, np.inf)
    c = EqualityBoxQP(9, backend="numpy")
    c._lib = lib  # this library (the loader is still deciding whether to keep it)
    if c.solve(A.T @ A + 1e-12 * np.eye(9), -A.T @ rng.standard_normal(4), np.zeros((0, 9)), np.zeros(0), -inf, inf) is not None:
        return False  # H^-1 without its digits and no rows: the stationarity check declines
    for case in range(24):
        H, g, E, f, lb, ub = _k.problem(rng, case % 4)
        if case == 20:
            f = f + 0.5  # rows out of the box
        c, p = EqualityBoxQP(len(g), backend="numpy"), EqualityBoxQP(len(g), backend="numpy")
        c._lib = lib  # this library (the loader is still deciding whether to keep it)
        if case == 21:
            c.side[:] = p.side[:] = 1  # a stale working set
        for g_k in (g, g + 0.05 * rng.standard_normal(len(g))):  # cold, then warm
            xc, xp = c.solve(H, g_k, E, f, lb, ub), p.solve(H, g_k, E, f, lb, ub)
            if (xc is None) != (xp is None) or not np.array_equal(c.side, p.side):
                return False
            if xc is not None and not (np.allclose(xc, xp, rtol=1e-9, atol=1e-11) and np.all(xc >= lb) and np.all(xc <= ub)):
                return False
    return True


def _kernel_lib() -> ctypes.CDLL | None:
    """The compiled loop, or None (numpy then runs; see :mod:`occtrl._kernel`)."""
    return _kernel.load("equality_box", _k.C_SOURCE, _k.declare, _self_test)
