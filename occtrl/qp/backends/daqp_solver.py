"""DAQP (dual active set, dense), one persistent workspace per structure."""

from __future__ import annotations

import daqp
import numpy as np

from ...exceptions import InputError
from ..problem import QPProblem
from ..solver import QPSolver

#: DAQP's exit flags (DAQP 0.11, ``daqp/include/constants.h``)
_FLAGS = {1: "solved", 2: "solved", -1: "infeasible", -2: "failed", -3: "unbounded", -4: "max_iter", -5: "failed", -6: "failed", -7: "time_limit"}
_ACTIVE, _LOWER = 1, 2  # sense bits: active constraint (warm start), its lower bound active
_EQUALITY = 5


class DaqpSolver(QPSolver):
    """DAQP (Arnstrom, Bemporad & Axehill 2022, "A dual active-set solver for embedded
    quadratic programming using recursive LDL' updates", IEEE TAC) on dense matrices.

    Constraint order inside DAQP: simple bounds, then A (sense 5, equalities), then C. The
    ``daqp.Model`` workspace is set up once and updated; it keeps the last working set, which
    is the warm start of the next solve. A given start sets the working set from the signs of
    the multipliers ``z0, z_box0`` (or, with ``x0`` alone, from the constraints active at x0).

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
        self._stale = False  # the model holds an older H (see _solve)
        self._free_idx = np.r_[np.arange(n), n + me + np.arange(mi)]  # bounds and C rows in DAQP's order
        self._kept = self._sense0.copy()  # the working set of the last solve, as a sense array
        self._fill()
        self._model = daqp.Model()
        self._model.settings = settings
        flag, _ = self._model.setup(self._P, self._q, self._M, self._bu, self._bl, self._sense0)
        self._ready = flag >= 0  # fails on e.g. dependent, inconsistent equalities
        self._changed.clear()

    def _fill(self) -> None:
        n, me = self.n, self.n_eq
        M, bu, bl, inf = self._M, self._bu, self._bl, self.infinity
        M[:me] = self._A
        M[me:] = self._C
        np.clip(self._ub, -inf, inf, out=bu[:n])
        np.clip(self._lb, -inf, inf, out=bl[:n])
        bu[n : n + me] = self._b
        bl[n : n + me] = self._b
        np.clip(self._u, -inf, inf, out=bu[n + me :])
        np.clip(self._l, -inf, inf, out=bl[n + me :])

    def reset(self) -> None:
        self._cold = True

    def _start_sense(self, x0, z0, z_box0) -> np.ndarray:
        """Working set of a given start: active where a multiplier is non-zero (its sign
        picks the bound), else where x0 is within the primal tolerance of a bound."""
        sense = self._sense0.copy()
        n, me = self.n, self.n_eq
        lam = None
        if z0 is not None or z_box0 is not None:
            lam = np.concatenate([np.zeros(n) if z_box0 is None else z_box0, np.zeros(self.n_in) if z0 is None else z0])
            up, lo = lam > 0, lam < 0
        else:
            tol = self._settings["primal_tol"]
            v = np.concatenate([x0, self._C @ x0])
            hi = np.concatenate([self._bu[:n], self._bu[n + me :]])
            low = np.concatenate([self._bl[:n], self._bl[n + me :]])
            up, lo = v >= hi - tol, (v <= low + tol) & (low > -self.infinity)
            up &= hi < self.infinity
        idx = np.r_[np.arange(n), n + me + np.arange(self.n_in)]
        sense[idx[up]] |= _ACTIVE
        sense[idx[lo]] |= _ACTIVE | _LOWER
        return sense

    def _solve(self, x0, y0, z0, z_box0):
        n, me = self.n, self.n_eq
        ch = self._changed
        if ch:
            self._fill()
        if self._ready and ("P" in ch or self._stale):
            # DAQP 0.11: Model.update(H=...) costs 1.2-2.6 x a whole one-shot daqp.solve of the
            # same problem (n = 98, bounds only, measured): with a new Hessian, solve one-shot from
            # the working set the model would have used; the model is refreshed once H stays.
            if x0 is not None:
                sense = self._start_sense(np.asarray(x0, float), z0, z_box0)
            else:
                sense = self._kept if self.warm_start and not self._cold else self._sense0
            self._cold = False
            if "P" in ch:
                self._stale = True
                out = daqp.solve(self._P, self._q, self._M, self._bu, self._bl, sense, **self._settings)
                return self._outcome(*out)
            self._model.update(H=self._P, f=self._q, A=self._M if self._M.shape[0] else None, bupper=self._bu, blower=self._bl, sense=sense)
            self._stale = False
            return self._outcome(*self._model.solve())
        if not self._ready:  # set up again with the current values
            self._model = daqp.Model()
            self._model.settings = self._settings
            flag, _ = self._model.setup(self._P, self._q, self._M, self._bu, self._bl, self._sense0)
            self._ready = flag >= 0
            if not self._ready:
                nan = np.full(n, np.nan)
                return nan, np.zeros(me), np.zeros(self.n_in), np.zeros(n), "failed", f"setup exitflag {flag}", 0
        elif ch or x0 is not None or not self.warm_start or self._cold:
            kw = {}
            if "q" in ch:
                kw["f"] = self._q
            if ch & {"A", "C"} and self._M.shape[0]:  # an empty A cannot be passed (buffer access)
                kw["A"] = self._M
            if ch & {"b", "l", "u", "lb", "ub"}:
                kw["bupper"], kw["blower"] = self._bu, self._bl
            if x0 is not None:
                kw["sense"] = self._start_sense(np.asarray(x0, float), z0, z_box0)
            elif not self.warm_start or self._cold:
                kw["sense"] = self._sense0  # explicit sense: the previous working set is dropped
            self._cold = False
            if kw:
                self._model.update(**kw)
        return self._outcome(*self._model.solve())

    def _outcome(self, x, fval, flag, info):
        n, me = self.n, self.n_eq
        flag = int(flag)
        lam = np.asarray(info["lam"], float)
        kept, idx = self._sense0.copy(), self._free_idx
        kept[idx[lam[idx] > 0]] |= _ACTIVE
        kept[idx[lam[idx] < 0]] |= _ACTIVE | _LOWER
        self._kept = kept
        status = _FLAGS.get(flag, "failed")
        return np.array(x, float), lam[n : n + me].copy(), lam[n + me :].copy(), lam[:n].copy(), status, f"exitflag {flag}", int(info["iterations"])
