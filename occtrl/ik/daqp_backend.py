"""DAQP (dual active set), one persistent workspace per QP structure."""

from __future__ import annotations

import daqp
import numpy as np

from .qp_backend import BIG, QPBackend

_INF = 1e30


class DaqpBackend(QPBackend):
    """DAQP with simple bounds first, then ``A`` (equalities, sense 5) and ``C``.

    The workspace is set up once per structure and updated in place; DAQP keeps the
    previous working set, which warm-starts the next solve.
    """

    name = "daqp"

    def _setup(self, H, g, A, b, C, u, lb, ub) -> None:
        n, me, mi = H.shape[0], A.shape[0], C.shape[0]
        self._sense = np.r_[np.zeros(n), np.full(me, 5), np.zeros(mi)].astype(np.int32)
        self._M = None
        self._model = daqp.Model()
        M, bu, bl = self._data(A, b, C, u, lb, ub)
        # eq_reduction: eliminate the equalities first; the dual active set otherwise fails
        # ("infeasible") on pinned rows + active bounds that leave (almost) no freedom
        self._model.settings = {"primal_tol": self.eps, "iter_limit": 2000, "eq_reduction": 1}
        flag, _ = self._model.setup(H, g, M, bu, bl, self._sense)
        self._set_up = flag >= 0  # fails on e.g. dependent, inconsistent equalities

    def _data(self, A, b, C, u, lb, ub):
        n, me, mi = lb.shape[0], A.shape[0], C.shape[0]
        if getattr(self, "_M", None) is None or self._M.shape != (me + mi, n):
            self._M = np.zeros((me + mi, n))
            self._bu = np.zeros(n + me + mi)
            self._bl = np.zeros(n + me + mi)
            self._bl[n + me :] = -_INF
        M, bu, bl = self._M, self._bu, self._bl
        M[:me] = A
        M[me:] = C
        bu[:n] = ub
        bu[n : n + me] = b
        bu[n + me :] = u
        bl[:n] = lb
        bl[n : n + me] = b
        # DAQP's infinity is 1e30: 1e20 would be a real (and badly scaled) bound
        bu[bu >= BIG] = _INF
        bl[bl <= -BIG] = -_INF
        return M, bu, bl

    def _update(self, H, g, A, b, C, u, lb, ub) -> None:
        M, bu, bl = self._data(A, b, C, u, lb, ub)
        # an empty A cannot be passed to update (buffer access): leave it out
        self._model.update(H=H, f=g, A=M if M.shape[0] else None, bupper=bu, blower=bl)

    def _solve(self) -> np.ndarray:
        if not self._set_up:
            self._shape = None  # set up again next time
            self.ok = False
            return np.full(self._sense.shape[0] - self._M.shape[0], np.nan)
        x, _, flag, info = self._model.solve()
        self._last_flag = flag
        self.iterations = int(info["iterations"])
        self.ok = flag >= 1
        return np.array(x)
