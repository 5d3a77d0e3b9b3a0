"""A small exact QP for the pinned route of a hierarchy: equalities and box bounds only."""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack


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

    Args:
        n: number of variables.
        max_iter: bound on the active-set iterations per call.
        tol: primal and dual tolerance of the KKT check (units of x and of the gradient).
    """

    def __init__(self, n: int, max_iter: int = 10, tol: float = 1e-9) -> None:
        self.n = n
        self.max_iter = max_iter
        self.tol = tol
        self.side = np.zeros(n, dtype=np.int8)  # working set: -1 at lower bound, +1 at upper, 0 free
        self.iterations = 0
        self._key = None
        self._Hinv: np.ndarray | None = None
        self._well = False
        self._eye = np.eye(n)
        self._B: np.ndarray | None = None  # the working set the row buffers hold
        self._M = self._HM = self._rhs = np.zeros(0)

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
        self._B = None  # the cached columns of H^-1 are stale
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

    def _rows(self, B: np.ndarray, E: np.ndarray, HE: np.ndarray, Hinv: np.ndarray) -> None:
        """Buffers ``M = [E; I_B]``, ``HM = H^-1 M'`` for the working set B (the I_B rows and
        H^-1 columns are rewritten only when B changes)."""
        m, k = E.shape[0], B.size
        if self._B is None or not np.array_equal(B, self._B) or self._M.shape[0] != m + k:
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
        warm = bool(self.side.any())
        x = self._solve(H, g, E, f, lb, ub, H_key)
        if x is None and warm:
            self.side[:] = 0
            x = self._solve(H, g, E, f, lb, ub, H_key)
        if x is None:
            self.side[:] = 0
        return x

    def _solve(self, H, g, E, f, lb, ub, H_key) -> np.ndarray | None:
        side, tol = self.side, self.tol
        Hinv = self._inverse(H, H_key)
        if Hinv is None:
            return None
        m = E.shape[0]
        u = Hinv @ g
        HE = (E @ Hinv).T  # H^-1 E' (H^-1 symmetric; a transposed right operand is slower)
        fu = f + E @ u
        ftol = tol * (1.0 + np.abs(f).max(initial=0.0))
        backup: np.ndarray | None = None  # the working set before a multi-bound addition
        x_prev = np.zeros(self.n)  # the iterate that addition came from
        for it in range(1, self.max_iter + 1):
            self.iterations = it
            B = np.flatnonzero(side)
            if B.size:  # the working set's bounds as rows x_B = bound
                sB = side[B]
                fB = np.where(sB < 0, lb[B], ub[B])
                if not np.isfinite(fB).all():  # a bound that disappeared frees its variable
                    side[B[~np.isfinite(fB)]] = 0
                    continue
                self._rows(B, E, HE, Hinv)
                M, HM, rhs = self._M, self._HM, self._rhs
                rhs[:m] = fu
                rhs[m:] = fB + u[B]
            else:
                M, HM, rhs = E, HE, fu
            if M.shape[0] == 0:  # no row: the unconstrained minimiser
                x, lam, c = -u, rhs, None
            else:
                S = M @ HM
                c, lam, info = lapack.dposv(S, rhs, lower=1)
                if info != 0:  # singular: dependent rows (consistent when the QP is feasible)
                    lam, c = self._pinv_solve(S, rhs), None
                x = HM @ lam
                x -= u
            r = rhs - M @ (x + u)  # = fa - M x
            if m and np.abs(r).max() > 0.1 * ftol:  # iterative refinement (ill-conditioned H)
                dlam = lapack.dpotrs(c, r, lower=1)[0] if c is not None else self._pinv_solve(S, r)
                x += HM @ dlam
                lam += dlam
                if np.abs(rhs - M @ (x + u)).max() > ftol:
                    if backup is None:
                        return None  # infeasible rows: let a general solver decide
                    side[:], backup = backup, None  # too many bounds at once: one at a time
                    self._add_worst(x_prev, lb, ub)
                    continue
            # primal-dual active-set update (Hintermueller, Ito & Kunisch 2002, "The primal-dual
            # active set strategy as a semismooth Newton method", SIAM J. Optim. 13(3)): fix the
            # free variables outside their bounds and release the fixed ones whose multiplier
            # z_B = -lam_B has the wrong sign (>= 0 at an upper bound, <= 0 at a lower one),
            # both at once; no change means the KKT conditions hold
            out_lo, out_hi = x < lb - tol, x > ub + tol
            changed = bool(out_lo.any() or out_hi.any())
            if B.size:
                wrong = sB * lam[m:] > tol
                if wrong.any():
                    side[B[wrong]] = 0
                    changed = True
            if changed:
                backup, x_prev = side.copy(), x.copy()
                side[out_lo], side[out_hi] = -1, 1
                continue
            if self._well:
                return x
            # stationarity H x + g = M' lam: H^-1 loses digits when H is ill-conditioned
            res = H @ x + g
            if M.shape[0]:
                res -= M.T @ lam
            if np.abs(res).max() > 1e-8 * (1.0 + np.abs(g).max()):
                return None
            return x
        return None
