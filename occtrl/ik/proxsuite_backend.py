"""proxsuite's dense ProxQP, persistent and warm-started."""

from __future__ import annotations

import numpy as np
import proxsuite

from .qp_backend import BIG, QPBackend


class ProxsuiteBackend(QPBackend):
    """Dense ProxQP with box constraints; ``update`` + warm start from the previous result."""

    name = "proxsuite"

    def _setup(self, H, g, A, b, C, u, lb, ub) -> None:
        n, me, mi = H.shape[0], A.shape[0], C.shape[0]
        self._qp = proxsuite.proxqp.dense.QP(n, me, mi, True)
        s = self._qp.settings
        s.eps_abs = self.eps
        s.eps_rel = 0.0
        s.verbose = False
        s.max_iter = 10000
        # pinned higher-level rows + active bounds make these problems degenerate: the
        # default infeasibility test (1e-4) fires on feasible ones
        s.eps_primal_inf = 1e-14
        s.eps_dual_inf = 1e-14
        self._lo = np.full(mi, -BIG)
        self._qp.init(H=H, g=g, A=A if me else None, b=b if me else None, C=C if mi else None,
                      l=self._lo if mi else None, u=u if mi else None, l_box=lb, u_box=ub)
        self._warm = False  # warm start only once a result exists (proxsuite crashes otherwise)

    def _update(self, H, g, A, b, C, u, lb, ub) -> None:
        me, mi = A.shape[0], C.shape[0]
        self._qp.update(H=H, g=g, A=A if me else None, b=b if me else None, C=C if mi else None,
                        l=self._lo if mi else None, u=u if mi else None, l_box=lb, u_box=ub)

    def _solve(self) -> np.ndarray:
        if not self._warm:
            self._qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS
        self._qp.solve()
        if not self._warm:
            self._qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            self._warm = True
        r = self._qp.results
        self.iterations = int(r.info.iter)
        self.status = r.info.status
        self.ok = r.info.status == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
        return np.array(r.x)
