"""OSQP, persistent (fixed dense sparsity pattern, values updated) and warm-started."""

from __future__ import annotations

import ctypes
import os
import sys

import numpy as np
import osqp
import scipy.sparse as sp

from .qp_backend import BIG, QPBackend

_LIBC = ctypes.CDLL(None)


class OsqpBackend(QPBackend):
    """OSQP with the constraint matrix ``[A; C; I]``; polished solutions, tolerance ``eps``."""

    name = "osqp"

    def __init__(self, eps: float = 1e-6) -> None:
        # ADMM rarely reaches 1e-9 within its iteration budget on these degenerate QPs;
        # polishing (an active-set solve at the end) brings the answer to machine accuracy
        super().__init__(eps)

    def _setup(self, H, g, A, b, C, u, lb, ub) -> None:
        n, me, mi = H.shape[0], A.shape[0], C.shape[0]
        m = me + mi
        # upper triangle of H, column by column (CSC order), every entry kept in the pattern
        self._ri, self._ci = np.triu_indices(n)
        order = np.lexsort((self._ri, self._ci))
        self._ri, self._ci = self._ri[order], self._ci[order]
        P = sp.csc_matrix((H[self._ri, self._ci], self._ri, np.r_[0, np.cumsum(np.arange(1, n + 1))]), shape=(n, n))
        rows = np.concatenate([np.r_[np.arange(m), m + j] for j in range(n)])
        indptr = np.arange(0, (m + 1) * n + 1, m + 1)
        self._ones = np.ones((1, n))
        M = sp.csc_matrix((self._values(A, C), rows, indptr), shape=(m + n, n))
        l, uu = self._bounds(b, u, lb, ub)
        self._solver = osqp.OSQP()
        self._solver.setup(P, g, M, l, uu, eps_abs=self.eps, eps_rel=self.eps, polishing=True, verbose=False, eps_prim_inf=1e-14, eps_dual_inf=1e-14,
                           max_iter=4000, warm_starting=True)

    def _values(self, A, C) -> np.ndarray:
        return np.vstack([A, C, self._ones]).ravel(order="F")

    @staticmethod
    def _bounds(b, u, lb, ub):
        mi = u.shape[0]
        return np.concatenate([b, np.full(mi, -BIG), lb]), np.concatenate([b, u, ub])

    def _update(self, H, g, A, b, C, u, lb, ub) -> None:
        l, uu = self._bounds(b, u, lb, ub)
        self._solver.update(q=g, l=l, u=uu, Px=H[self._ri, self._ci], Ax=self._values(A, C))

    def _solve(self) -> np.ndarray:
        # OSQP's polishing prints from C even with verbose=False: silence file descriptor 1
        sys.stdout.flush()
        saved = os.dup(1)
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(devnull, 1)
            r = self._solver.solve(raise_error=False)
        finally:
            _LIBC.fflush(None)  # C's stdout buffer, before fd 1 is restored
            os.dup2(saved, 1)
            os.close(saved)
            os.close(devnull)
        self.iterations = int(r.info.iter)
        self.status = r.info.status
        self.ok = r.info.status_val in (1, 2)  # solved, solved inaccurate
        return np.array(r.x)
