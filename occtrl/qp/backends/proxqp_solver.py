"""proxsuite's dense ProxQP, persistent and warm-started."""

from __future__ import annotations

import numpy as np
from proxsuite import proxqp

from ...exceptions import InputError
from ..problem import QPProblem
from ..solver import QPSolver, clamp

_OUT = proxqp.QPSolverOutput
_STATUS = {
    _OUT.PROXQP_SOLVED: "solved",
    _OUT.PROXQP_MAX_ITER_REACHED: "max_iter",
    _OUT.PROXQP_PRIMAL_INFEASIBLE: "infeasible",
    _OUT.PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE: "infeasible",
    _OUT.PROXQP_DUAL_INFEASIBLE: "unbounded",
}


class ProxqpSolver(QPSolver):
    """Dense ProxQP (Bambade et al. 2022, "PROX-QP: Yet another quadratic programming solver
    for robotics and beyond", RSS) with box constraints.

    ProxQP has no time limit: its solves are bounded by iterations only, outer (``max_iter``)
    and inner (``max_iter_in``), so the worst case is ``max_iter * max_iter_in`` inner
    steps. Defaults ``max_iter = 1000`` and ``max_iter_in = 200`` (ProxQP's: 10000 and 1500,
    i.e. minutes on an infeasible MPC QP that it does not recognise); ``eps_abs = 1e-8``.
    A given start is used for the primal only: shifted multipliers of the rows made ProxQP
    stall or report infeasibility on always-feasible soft problems (proxsuite 0.8).
    """

    name = "proxqp"
    dense = True
    infinity = 1e20
    default_max_iter = 1000

    def _setup(self, problem: QPProblem) -> None:
        self._dense_setup(problem)
        n, me, mi = self.n, self.n_eq, self.n_in
        self._qp = proxqp.dense.QP(n, me, mi, True)
        s = self._qp.settings
        s.eps_abs = 1e-8
        s.eps_rel = 0.0
        s.verbose = False
        s.max_iter = self.max_iter
        s.max_iter_in = 200
        try:
            self._check_options(s, self.options)
        except (TypeError, AttributeError) as exc:
            raise InputError(f"solver 'proxqp': bad option ({exc})") from None
        self._initialized = False
        self._have_result = False

    def reset(self) -> None:
        self._have_result = False

    def _data(self):
        me, mi, inf = self.n_eq, self.n_in, self.infinity
        return dict(
            H=self._P, g=self._q,
            A=self._A if me else None, b=self._b if me else None,
            C=self._C if mi else None, l=clamp(self._l, inf) if mi else None, u=clamp(self._u, inf) if mi else None,
            l_box=clamp(self._lb, inf), u_box=clamp(self._ub, inf),
        )  # fmt: skip

    def _solve(self, x0, y0, z0, z_box0):
        qp, G = self._qp, proxqp.InitialGuess
        if not self._initialized:
            qp.init(**self._data())
            self._initialized = True
        elif self._changed:
            qp.update(**self._data())
        if x0 is not None:
            qp.settings.initial_guess = G.WARM_START
            qp.solve(np.asarray(x0, float), None, None)
        else:
            warm = self.warm_start and self._have_result
            # warm start only once a result exists (proxsuite crashes otherwise)
            qp.settings.initial_guess = G.WARM_START_WITH_PREVIOUS_RESULT if warm else G.NO_INITIAL_GUESS
            qp.solve()
        self._have_result = True
        r = qp.results
        st = r.info.status
        z = np.asarray(r.z, float)
        mi = self.n_in
        zb = z[mi:].copy() if z.size > mi else np.zeros(self.n)
        return np.array(r.x, float), np.array(r.y, float), z[:mi].copy(), zb, _STATUS.get(st, "failed"), str(st), int(r.info.iter)
