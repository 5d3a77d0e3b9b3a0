"""Any CasADi ``conic`` plugin (qpOASES, HiGHS, qrqp, and CasADi's routes to OSQP, ProxQP, DAQP)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.sparse as sp

from ...exceptions import InputError
from ..problem import QPProblem, upper_triangle
from ..solver import QPSolver

#: CasADi 3.8.2 ``conic`` plugins that load here (DESIGN.md) and solve these QPs; hpipm
#: needs the stage structure (:class:`~occtrl.qp.backends.hpipm_solver.HpipmSolver`).
CONIC_PLUGINS = ("qpoases", "highs", "qrqp", "osqp", "proxqp", "daqp")


def _bounds_options(plugin: str, max_iter: int, time_limit: float) -> dict[str, Any]:
    """Iteration and time bounds in each plugin's own names (time where CasADi's interface
    has one: qpOASES, HiGHS; iterations only for qrqp, ProxQP, and CasADi's OSQP and DAQP)."""
    timed = math.isfinite(time_limit)
    if plugin == "qpoases":
        return {"nWSR": max_iter, **({"CPUtime": time_limit} if timed else {})}
    if plugin == "highs":
        return {"highs": {"qp_iteration_limit": max_iter, **({"time_limit": time_limit} if timed else {})}}
    if plugin == "qrqp":
        return {"max_iter": max_iter}
    if plugin == "osqp":  # CasADi 3.8.2 bundles an OSQP without time_limit
        return {"osqp": {"max_iter": max_iter}}
    if plugin == "proxqp":
        return {"proxqp": {"max_iter": max_iter}}
    if plugin == "daqp":
        return {"daqp": {"iter_limit": max_iter}}  # CasADi's DAQP interface has no time_limit
    return {}


def _merge(a: dict, b: dict) -> dict:
    """``a`` updated by ``b``, nested dictionaries merged."""
    out = dict(a)
    for k, v in b.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


_DEFAULTS: dict[str, dict[str, Any]] = {
    "qpoases": {"printLevel": "none"},
    "osqp": {"osqp": {"verbose": False, "eps_abs": 1e-6, "eps_rel": 1e-6, "polishing": True}, "warm_start_primal": True},
    "proxqp": {"proxqp": {"eps_abs": 1e-8}, "warm_start_primal": True},
    "highs": {"highs": {"output_flag": False}},
    "qrqp": {"print_iter": False, "print_header": False, "print_info": False},
}


class ConicSolver(QPSolver):
    """A CasADi ``conic`` plugin on the sparse matrices (``[A; C]`` as CasADi's two-sided rows).

    CasADi's solvers keep no state between calls here: a warm start passes the previous
    solution (primal and multipliers) as the initial guess.

    Note: ``qrqp`` has reported success on wrong answers (DESIGN.md); the primal residual check
    catches infeasible ones, not sub-optimal ones.
    """

    dense = False
    infinity = math.inf  # CasADi takes inf
    default_max_iter = 10000

    def __init__(self, problem: QPProblem, *, plugin: str = "qpoases", **kwargs) -> None:
        if plugin not in CONIC_PLUGINS and plugin != "hpipm":
            raise InputError(f"conic plugin {plugin!r} is not one of {CONIC_PLUGINS}")
        self.plugin = plugin
        self.name = plugin if plugin in ("qpoases", "highs", "qrqp", "hpipm") else f"conic:{plugin}"
        super().__init__(problem, **kwargs)

    def _conic_options(self) -> dict[str, Any]:
        opts: dict[str, Any] = {"error_on_fail": False}
        opts = _merge(opts, _DEFAULTS.get(self.plugin, {}))
        opts = _merge(opts, _bounds_options(self.plugin, self.max_iter, self.time_limit))
        return _merge(opts, self.options)

    def _setup(self, problem: QPProblem) -> None:
        import casadi as ca

        self._ca = ca
        n, me, mi = self.n, self.n_eq, self.n_in
        self._q = problem.q.copy()
        self._b, self._l, self._u = problem.b.copy(), problem.l.copy(), problem.u.copy()
        self._lb, self._ub = problem.lb.copy(), problem.ub.copy()
        if sp.issparse(problem.P):
            Pu = upper_triangle(problem.P)
            self._Px = Pu.data.copy()
        else:  # full pattern: any later values fit
            ri, ci = np.triu_indices(n)
            Pu = upper_triangle(sp.csc_matrix((np.ones(ri.size), (ri, ci)), shape=(n, n)))
            self._Px = problem.P[Pu.tocoo().row, Pu.tocoo().col]
        self._Pu = Pu
        # the full symmetric pattern, and which upper-triangle value each of its entries is
        # (tags, never zero, so that no entry is dropped as a numerical zero)
        tag = Pu.copy()
        tag.data = np.arange(1.0, Pu.nnz + 1)
        tfull = (tag + sp.triu(tag, 1).T).tocsc()
        tfull.sort_indices()
        self._h_sp = ca.Sparsity(n, n, tfull.indptr.tolist(), tfull.indices.tolist())
        self._full_from_triu = tfull.data.astype(int) - 1
        dense_rows = not (sp.issparse(problem.A) or sp.issparse(problem.C))
        K = sp.vstack([sp.csc_matrix(problem.A), sp.csc_matrix(problem.C)], format="csc")
        if dense_rows:  # full pattern: any later values fit
            K = sp.csc_matrix(np.ones((me + mi, n)))
            K.data = np.vstack([problem.A, problem.C]).ravel(order="F")
        K.sort_indices()
        self._K = K
        self._dense_rows = dense_rows
        self._a_sp = ca.Sparsity(me + mi, n, K.indptr.tolist(), K.indices.tolist())
        self._A = K[:me]
        self._C = K[me:]
        opts = self._conic_options()
        try:
            self._solver = ca.conic("occtrl_qp", self.plugin, {"h": self._h_sp, "a": self._a_sp}, opts)
        except RuntimeError as exc:
            raise InputError(f"solver {self.name!r}: bad option ({str(exc).splitlines()[-1]})") from None
        self._last = None

    def _set_P(self, P, Px) -> None:
        if Px is not None:
            self._Px[:] = np.asarray(Px, float)
        elif sp.issparse(P):
            self._Px[:] = upper_triangle(P).data
        else:
            P = np.asarray(P, float)
            co = self._Pu.tocoo()
            self._Px[:] = P[co.row, co.col]
        self._changed.add("P")

    def _set_matrix(self, field: str, M) -> None:
        me = self.n_eq
        sl = slice(0, me) if field == "A" else slice(me, me + self.n_in)
        M = M.toarray() if sp.issparse(M) else np.asarray(M, float)
        full = self._K.toarray()
        full[sl] = M
        if self._dense_rows:
            self._K.data[:] = full.ravel(order="F")
        else:
            self._K.data[:] = full[self._K.tocoo().row, self._K.tocoo().col]
        self._A, self._C = self._K[:me], self._K[me:]
        self._changed.add(field)

    def reset(self) -> None:
        self._last = None

    def _solve(self, x0, y0, z0, z_box0):
        ca = self._ca
        me, mi = self.n_eq, self.n_in
        h = ca.DM(self._h_sp, self._Px[self._full_from_triu])
        a = ca.DM(self._a_sp, self._K.data)
        lba = np.concatenate([self._b, self._l])
        uba = np.concatenate([self._b, self._u])
        args = dict(h=h, g=self._q, a=a, lba=lba, uba=uba, lbx=self._lb, ubx=self._ub)
        if x0 is None and self.warm_start and self._last is not None:
            x0, lam_a, z_box0 = self._last
            y0, z0 = lam_a[:me], lam_a[me:]
        if x0 is not None:
            args["x0"] = np.asarray(x0, float)
            if z_box0 is not None:
                args["lam_x0"] = np.asarray(z_box0, float)
            if y0 is not None or z0 is not None:
                args["lam_a0"] = np.concatenate([np.zeros(me) if y0 is None else y0, np.zeros(mi) if z0 is None else z0])
        sol = self._solver(**args)
        stats = self._solver.stats()
        raw = str(stats.get("return_status", stats.get("success")))
        low = raw.lower()
        if stats.get("success", False):
            status = "solved"
        elif "infeas" in low:
            status = "infeasible"
        elif "unbounded" in low:
            status = "unbounded"
        elif "time" in low:
            status = "time_limit"
        elif "iter" in low or "nwsr" in low:
            status = "max_iter"
        else:
            status = "failed"
        it = stats.get("iter_count", stats.get("n_iter", -1))
        x = np.asarray(sol["x"]).ravel()
        lam_a = np.asarray(sol["lam_a"]).ravel()
        lam_x = np.asarray(sol["lam_x"]).ravel()
        if status == "solved":
            self._last = (x, lam_a, lam_x)
        return x, lam_a[:me].copy(), lam_a[me:].copy(), lam_x, status, raw, int(it) if it is not None else -1
