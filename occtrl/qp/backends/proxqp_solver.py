"""proxsuite's dense ProxQP, persistent and warm-started."""

from __future__ import annotations

import time

import numpy as np
from proxsuite import proxqp

from ...exceptions import InputError
from ..infeasibility import certifies_infeasible
from ..problem import QPProblem
from ..solver import QPSolver, clamp

#: outer iterations between two checks of the time and of an infeasibility certificate (the
#: QPs of this library solve in 5-30)
CHUNK = 50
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

    ProxQP has no time limit of its own: a solve runs in chunks of at most :data:`CHUNK`
    outer iterations (each of at most ``max_iter_in = 200`` inner ones), each continuing from
    the last, until it is solved, ``max_iter`` outer iterations in all, or ``time_limit``
    (a degenerate pinned level once took 577 s on iterations alone). ProxQP 0.8 does not
    recognise infeasible QPs with box constraints before its bounds (it reports
    ``MAX_ITER_REACHED`` at the point of least violation): after a chunk that did not
    solve, the rows its iterate violates are checked for a Farkas certificate
    (:func:`~occtrl.qp.infeasibility.certifies_infeasible`), which ends the solve as
    ``"infeasible"``. Defaults ``max_iter = 1000`` (ProxQP's 10000 and 1500 inner: minutes
    on an infeasible MPC QP), ``eps_abs = 1e-8``.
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
        self._outer = int(s.max_iter)  # (options may set it)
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
        t0 = time.perf_counter()
        s = qp.settings
        left, iterations = self._outer, 0
        while True:
            s.max_iter = min(CHUNK, left)
            if iterations:  # the next chunk continues from this one
                s.initial_guess = G.WARM_START_WITH_PREVIOUS_RESULT
                qp.solve()
            elif x0 is not None:
                s.initial_guess = G.WARM_START
                qp.solve(np.asarray(x0, float), None, None)
            else:
                # warm start only once a result exists (proxsuite crashes otherwise)
                warm = self.warm_start and self._have_result
                s.initial_guess = G.WARM_START_WITH_PREVIOUS_RESULT if warm else G.NO_INITIAL_GUESS
                qp.solve()
            self._have_result = True
            r = qp.results
            st = r.info.status
            iterations += int(r.info.iter)
            left -= s.max_iter
            status = _STATUS.get(st, "failed")
            if status != "max_iter" or left <= 0:
                break
            if certifies_infeasible(r.x, self._A, self._b, self._C, self._l, self._u, self._lb, self._ub):
                status = "infeasible"
                break
            if time.perf_counter() - t0 >= self.time_limit:
                status = "time_limit"
                break
        z = np.asarray(r.z, float)
        mi = self.n_in
        zb = z[mi:].copy() if z.size > mi else np.zeros(self.n)
        return np.array(r.x, float), np.array(r.y, float), z[:mi].copy(), zb, status, str(st), iterations
