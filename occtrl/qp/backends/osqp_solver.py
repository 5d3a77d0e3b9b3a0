"""OSQP (operator-splitting ADMM, sparse), persistent: patterns fixed, values updated."""

from __future__ import annotations

import ctypes
import os
import sys

import numpy as np
import osqp
import scipy.sparse as sp

from ...exceptions import InputError
from ..problem import QPProblem, upper_triangle
from ..solver import QPSolver, clamp

_LIBC = ctypes.CDLL(None)
#: OSQP 1.x ``status_val``
_STATUS = {1: "solved", 2: "inaccurate", 3: "infeasible", 4: "infeasible", 5: "unbounded", 6: "unbounded", 7: "max_iter", 8: "time_limit"}


def _pattern(M, rows: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(row, col) of the entries of M in the order its values are read (dense: every entry,
    row-major; sparse: CSC order)."""
    if sp.issparse(M):
        c = sp.csc_matrix(M)
        c.sort_indices()
        co = c.tocoo()
        return co.row, co.col
    r, c = np.divmod(np.arange(rows * n), n)
    return r, c


def _values(M) -> np.ndarray:
    if sp.issparse(M):
        c = sp.csc_matrix(M)
        c.sort_indices()
        return c.data
    return np.asarray(M, float).ravel()


class OsqpSolver(QPSolver):
    """OSQP (Stellato et al. 2020, "OSQP: an operator splitting solver for quadratic
    programs", Math. Prog. Comp.) with the constraint matrix ``[A; C; I_bounded]``.

    Sparse problems keep their patterns (the MPC's sparse form); dense ones are given a full
    pattern, so any values fit. A simple bound becomes an identity row when it is finite
    at construction (every variable of a dense problem gets one); an update cannot bound a
    variable that had none.

    Settings (``options``, OSQP's names): defaults ``eps_abs = eps_rel = 1e-6``, polishing on
    (an active-set step at the end that brings the answer to machine accuracy), warm
    starting on; ``max_iter`` and ``time_limit`` are OSQP's own.
    """

    name = "osqp"
    dense = False
    infinity = 1e30  # OSQP_INFTY
    default_max_iter = 20000

    def _setup(self, problem: QPProblem) -> None:
        n, me, mi = self.n, self.n_eq, self.n_in
        self._q = problem.q.copy()
        self._b, self._l, self._u = problem.b.copy(), problem.l.copy(), problem.u.copy()
        self._lb, self._ub = problem.lb.copy(), problem.ub.copy()
        # P: upper-triangle pattern (a dense P gets the full one)
        if sp.issparse(problem.P):
            U = upper_triangle(problem.P)
        else:
            ri, ci = np.triu_indices(n)
            U = sp.csc_matrix((np.arange(1.0, ri.size + 1), (ri, ci)), shape=(n, n))
            U.sort_indices()
            U.data = problem.P[U.tocoo().row, U.tocoo().col]
        co = U.tocoo()
        self._pr, self._pc = co.row, co.col
        self._Px = U.data.copy()
        self._Pmat = U
        # K = [A; C; E]: a tag per value gives the CSC order of the stacked values
        bounded = np.isfinite(problem.lb) | np.isfinite(problem.ub)
        if not problem.sparse:
            bounded[:] = True
        self._bounded = np.flatnonzero(bounded)
        nb = self._bounded.size
        ra, ca = _pattern(problem.A, me, n)
        rc, cc = _pattern(problem.C, mi, n)
        rows = np.concatenate([ra, me + rc, me + mi + np.arange(nb)])
        cols = np.concatenate([ca, cc, self._bounded])
        nnz = rows.size
        K = sp.csc_matrix((np.arange(1.0, nnz + 1), (rows, cols)), shape=(me + mi + nb, n))
        K.sort_indices()
        self._korder = K.data.astype(int) - 1  # K.data[i] = stacked[korder[i]]
        self._A_pat, self._C_pat = (ra, ca), (rc, cc)
        self._stack = np.concatenate([_values(problem.A), _values(problem.C), np.ones(nb)])
        self._na = ra.size
        self._nc = rc.size
        K.data = self._stack[self._korder]
        self._K = K
        # residual checks read A and C from the stacked matrix
        self._A = K[:me]
        self._C = K[me : me + mi]
        self._kl = np.zeros(me + mi + nb)
        self._ku = np.zeros(me + mi + nb)
        self._fill_bounds()
        settings = dict(verbose=False, eps_abs=1e-6, eps_rel=1e-6, polishing=True, warm_starting=True, max_iter=self.max_iter)
        if np.isfinite(self.time_limit):
            settings["time_limit"] = self.time_limit
        settings.update(self.options)
        self._solver = osqp.OSQP()
        try:
            self._solver.setup(P=U, q=self._q, A=K, l=self._kl, u=self._ku, **settings)
        except (TypeError, ValueError) as exc:
            raise InputError(f"solver 'osqp': bad option ({exc})") from None
        self._cold = False
        self._changed.clear()

    def _fill_bounds(self) -> None:
        me, mi, inf = self.n_eq, self.n_in, self.infinity
        kl, ku = self._kl, self._ku
        kl[:me] = self._b
        ku[:me] = self._b
        clamp(self._l, inf, kl[me : me + mi])
        clamp(self._u, inf, ku[me : me + mi])
        clamp(self._lb[self._bounded], inf, kl[me + mi :])
        clamp(self._ub[self._bounded], inf, ku[me + mi :])
        unbounded = np.ones(self.n, bool)
        unbounded[self._bounded] = False
        if unbounded.any() and (np.isfinite(self._lb[unbounded]).any() or np.isfinite(self._ub[unbounded]).any()):
            raise InputError("solver 'osqp': a variable without a bound at construction cannot be bounded by update")

    def _set_P(self, P, Px) -> None:
        if Px is not None:
            Px = np.asarray(Px, float)
            if Px.shape != self._Px.shape:
                raise InputError(f"osqp.update: Px must have shape {self._Px.shape}, got {Px.shape}")
            self._Px[:] = Px
        elif sp.issparse(P):
            U = upper_triangle(P)
            if U.nnz != self._Px.size or not np.array_equal(U.indices, self._Pmat.indices):
                raise InputError("osqp.update: P's sparsity pattern differs from the one at construction")
            self._Px[:] = U.data
        else:
            P = np.asarray(P, float)
            if P.shape != (self.n, self.n):
                raise InputError(f"osqp.update: P must have shape ({self.n}, {self.n}), got {P.shape}")
            self._Px[:] = P[self._pr, self._pc]
        self._changed.add("P")

    def _set_matrix(self, field: str, M) -> None:
        rows, n = (self.n_eq if field == "A" else self.n_in), self.n
        pat = self._A_pat if field == "A" else self._C_pat
        if sp.issparse(M):
            vals = _values(M)
            if vals.size != pat[0].size:
                raise InputError(f"osqp.update: {field}'s sparsity pattern differs from the one at construction")
        else:
            M = np.asarray(M, float)
            if M.shape != (rows, n):
                raise InputError(f"osqp.update: {field} must have shape ({rows}, {n}), got {M.shape}")
            vals = M[pat]
        start = 0 if field == "A" else self._na
        self._stack[start : start + vals.size] = vals
        self._changed.add(field)

    def reset(self) -> None:
        self._cold = True

    def _solve(self, x0, y0, z0, z_box0):
        n, me, mi = self.n, self.n_eq, self.n_in
        ch = self._changed
        kw = {}
        if "P" in ch:
            kw["Px"] = self._Px
        if "q" in ch:
            kw["q"] = self._q
        if ch & {"A", "C"}:
            self._K.data[:] = self._stack[self._korder]
            kw["Ax"] = self._K.data
            self._A = self._K[:me]
            self._C = self._K[me : me + mi]
        if ch & {"b", "l", "u", "lb", "ub"}:
            self._fill_bounds()
            kw["l"], kw["u"] = self._kl, self._ku
        if kw:
            self._solver.update(**kw)
        if x0 is not None:
            y = np.zeros(self._kl.size)
            if y0 is not None:
                y[:me] = y0
            if z0 is not None:
                y[me : me + mi] = z0
            if z_box0 is not None:
                y[me + mi :] = np.asarray(z_box0)[self._bounded]
            self._solver.warm_start(x=np.asarray(x0, float), y=y)
        elif not self.warm_start or self._cold:  # OSQP would otherwise reuse its last iterate
            self._solver.warm_start(x=np.zeros(n), y=np.zeros(self._kl.size))
        self._cold = False
        r = self._quiet_solve()
        status = _STATUS.get(int(r.info.status_val), "failed")
        x = np.array(r.x, float) if r.x is not None else np.full(n, np.nan)
        yy = np.array(r.y, float) if r.y is not None else np.zeros(self._kl.size)
        if not np.all(np.isfinite(yy)):
            yy = np.zeros(self._kl.size)
        zb = np.zeros(n)
        zb[self._bounded] = yy[me + mi :]
        return x, yy[:me].copy(), yy[me : me + mi].copy(), zb, status, str(r.info.status), int(r.info.iter)

    def _quiet_solve(self):
        # OSQP's polishing prints from C even with verbose=False: silence file descriptor 1
        sys.stdout.flush()
        saved = os.dup(1)
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(devnull, 1)
            return self._solver.solve(raise_error=False)
        finally:
            _LIBC.fflush(None)  # C's stdout buffer, before fd 1 is restored
            os.dup2(saved, 1)
            os.close(saved)
            os.close(devnull)
