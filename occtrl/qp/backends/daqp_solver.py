"""DAQP (dual active set, dense), one persistent workspace per structure."""

from __future__ import annotations

import daqp
import numpy as np

from ...exceptions import InputError
from ..problem import QPProblem
from ..solver import QPSolver, clamp

#: DAQP's exit flags (DAQP 0.11, ``daqp/include/constants.h``)
EXIT_FLAGS = {1: "solved", 2: "solved", -1: "infeasible", -2: "failed", -3: "unbounded", -4: "max_iter", -5: "failed", -6: "failed", -7: "time_limit"}
_EQUALITY = 5


class DaqpSolver(QPSolver):
    """DAQP (Arnstrom, Bemporad & Axehill 2022, "A dual active-set solver for embedded
    quadratic programming using recursive LDL' updates", IEEE TAC) on dense matrices.

    Constraint order inside DAQP: simple bounds, then A (sense 5, equalities), then C. The
    ``daqp.Model`` workspace is set up once and updated; it keeps the last working set, which
    is the warm start of the next solve. A given start (``x0``) goes to DAQP's one-shot solve
    with its primal warm start (faster on the MPC's QPs, whose Hessian changes every step).

    Settings (``options``, DAQP's names): defaults ``primal_tol=1e-8``; ``max_iter`` is
    ``iter_limit``, ``time_limit`` DAQP's own. With equality rows the equalities are
    eliminated first (``eq_reduction=1``): the dual active set otherwise fails ("infeasible")
    on equality rows plus active bounds that leave (almost) no freedom.
    """

    name = "daqp"
    dense = True
    infinity = 1e30  # DAQP_INF: 1e20 would be a real, badly scaled bound

    def _setup(self, problem: QPProblem) -> None:
        self._dense_setup(problem)
        n, me, mi = self.n, self.n_eq, self.n_in
        self._M = np.zeros((me + mi, n))
        self._bu = np.zeros(n + me + mi)
        self._bl = np.zeros(n + me + mi)
        self._sense0 = np.r_[np.zeros(n), np.full(me, _EQUALITY), np.zeros(mi)].astype(np.int32)
        settings = {"primal_tol": 1e-8, "iter_limit": self.max_iter, "time_limit": 0.0 if self.time_limit == np.inf else self.time_limit}
        if me:
            settings["eq_reduction"] = 1
        unknown = set(self.options) - set(daqp.Model().settings)
        if unknown:
            raise InputError(f"solver 'daqp': unknown option(s) {sorted(unknown)}")
        settings.update(self.options)
        self._settings = settings
        self._cold = False
        self._stale = False
        self._fill()
        self._model = daqp.Model()
        self._model.settings = settings
        flag, _ = self._model.setup(self._P, self._q, self._M, self._bu, self._bl, self._sense0)
        self._ready = flag >= 0  # fails on e.g. dependent, inconsistent equalities
        self._changed.clear()

    def _fill(self, matrices: bool = True, bounds: bool = True) -> None:
        n, me = self.n, self.n_eq
        M, bu, bl, inf = self._M, self._bu, self._bl, self.infinity
        if matrices:
            M[:me] = self._A
            M[me:] = self._C
        if bounds:
            clamp(self._ub, inf, bu[:n])
            clamp(self._lb, inf, bl[:n])
            bu[n : n + me] = self._b
            bl[n : n + me] = self._b
            clamp(self._u, inf, bu[n + me :])
            clamp(self._l, inf, bl[n + me :])

    def reset(self) -> None:
        self._cold = True

    def _solve(self, x0, y0, z0, z_box0):
        n, me = self.n, self.n_eq
        ch = self._changed
        if ch:
            self._fill(matrices=bool(ch & {"A", "C"}), bounds=bool(ch & {"b", "l", "u", "lb", "ub"}))
        if x0 is not None:
            # a given start: DAQP's own primal warm start of a one-shot solve (measured 1.4x
            # faster than rebuilding the workspace's working set from it, on the MPC's QPs);
            # the workspace is refreshed on its next use
            self._stale = True
            x, _, flag, info = daqp.solve(self._P, self._q, self._M, self._bu, self._bl, self._sense0,
                                          primal_start=np.array(x0, dtype=float), **self._settings)  # fmt: skip
            return self._out(x, flag, info)
        if self._stale:  # the workspace missed the updates of one-shot solves
            ch = ch | {"P", "q", "A", "b"}
            self._stale = False
        if not self._ready:  # set up again with the current values
            self._model = daqp.Model()
            self._model.settings = self._settings
            flag, _ = self._model.setup(self._P, self._q, self._M, self._bu, self._bl, self._sense0)
            self._ready = flag >= 0
            if not self._ready:
                nan = np.full(n, np.nan)
                return nan, np.zeros(me), np.zeros(self.n_in), np.zeros(n), self._setup_status(), f"setup exitflag {flag}", 0
        elif ch or not self.warm_start or self._cold:
            kw = {}
            if "P" in ch:
                kw["H"] = self._P
            if "q" in ch:
                kw["f"] = self._q
            if ch & {"A", "C"} and self._M.shape[0]:  # an empty A cannot be passed (buffer access)
                kw["A"] = self._M
            if ch & {"b", "l", "u", "lb", "ub"}:
                kw["bupper"], kw["blower"] = self._bu, self._bl
            if not self.warm_start or self._cold:
                kw["sense"] = self._sense0  # explicit sense: the previous working set is dropped
            self._cold = False
            if kw:
                self._model.update(**kw)
        x, _, flag, info = self._model.solve()
        return self._out(x, flag, info)

    def _setup_status(self) -> str:
        """``"infeasible"`` when a failed setup has inconsistent equalities (their least-squares
        residual r, with ``A'r = 0`` and ``b'r = |r|² > 0``, is a Farkas certificate), else
        ``"failed"`` (DAQP rejects dependent ones too)."""
        if not self.n_eq:
            return "failed"
        A, b = self._A, self._b
        r = b - A @ np.linalg.lstsq(A, b, rcond=None)[0]
        return "infeasible" if float(np.abs(r).max()) > self.feasibility_tol * (1.0 + float(np.abs(b).max())) else "failed"

    def _out(self, x, flag, info):
        n, me = self.n, self.n_eq
        flag = int(flag)
        lam = np.asarray(info["lam"], float)
        status = EXIT_FLAGS.get(flag, "failed")
        return np.array(x, float), lam[n : n + me].copy(), lam[n + me :].copy(), lam[:n].copy(), status, f"exitflag {flag}", int(info["iterations"])
