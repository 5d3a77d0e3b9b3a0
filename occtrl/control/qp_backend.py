"""QP solvers behind :class:`~occtrl.control.mpc.MPC`, one interface for all.

Each backend solves ``min 1/2 w' P w + q' w  s.t.  lc <= C w <= uc,  lw <= w <= uw`` where
the sparsity of ``P``, the matrix ``C`` and the simple bounds ``lw, uw`` are fixed when the
backend is built (the MPC's horizon shape) and ``P``'s values, ``q``, ``lc``, ``uc`` change
per solve. ``P`` arrives as the values of its upper triangle in compressed-column order,
or, for the dense backends (``dense = True``), as the full (nw, nw) matrix.

Backends: ``osqp`` (OSQP, sparse ADMM), ``daqp`` (DAQP, dense dual active set), ``proxqp``
(proxsuite's dense ProxQP) called directly, ``hpipm`` (HPIPM's Riccati interior point via
CasADi ``conic``, on the stage-ordered sparse form) and ``conic:<plugin>`` for other CasADi
``conic`` plugins (``qpoases``, ``highs`` ...). They share the dual sign convention of CasADi: a
positive multiplier means the upper bound is active.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from ..exceptions import InputError, UnknownNameError

#: Normalized statuses reported by every backend.
STATUSES = ("solved", "inaccurate", "infeasible", "max_iter", "failed")


@dataclass
class QPResult:
    """Outcome of one QP solve.

    Attributes:
        w: primal solution (nw,).
        lam_w: multipliers of the simple bounds (nw,).
        lam_c: multipliers of the rows of C (nc,).
        status: one of :data:`STATUSES`.
        raw_status: the solver's own status text or code.
        iterations: solver iterations (ADMM, active-set or interior-point steps).
    """

    w: np.ndarray
    lam_w: np.ndarray
    lam_c: np.ndarray
    status: str
    raw_status: str
    iterations: int


class QPBackend(ABC):
    """A QP solver set up once for a fixed problem structure.

    Args:
        P_pattern: upper triangle of the Hessian's sparsity, ``scipy.sparse.csc_matrix``
            (nw, nw) (values ignored); the ``Px`` passed to :meth:`solve` follow its order.
        C: constraint matrix (nc, nw), constant.
        lw, uw: simple bounds (nw,), ``±inf`` where absent.
        options: solver settings passed through (names of the solver's own API).
    """

    #: True for backends that work on dense matrices (prefer the condensed QP).
    dense: bool = False

    def __init__(self, P_pattern: sp.csc_matrix, C: sp.csc_matrix, lw: np.ndarray, uw: np.ndarray, options: dict[str, Any]) -> None:
        self.nw = P_pattern.shape[0]
        self.nc = C.shape[0]
        self.P_pattern = sp.csc_matrix(P_pattern)
        self.P_pattern.sort_indices()
        self.C = sp.csc_matrix(C)
        self.lw, self.uw = np.asarray(lw, float), np.asarray(uw, float)
        self.options = dict(options)
        # scatter of the upper-triangle values into a dense symmetric matrix
        Pc = self.P_pattern.tocoo()
        self._pr, self._pc = Pc.row.copy(), Pc.col.copy()
        order = np.lexsort((self._pr, self._pc))  # csc order: by column then row
        self._pr, self._pc = self._pr[order], self._pc[order]

    def dense_P(self, Px: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Dense symmetric (nw, nw) Hessian from upper-triangle values (or as given if full)."""
        if Px.ndim == 2:
            return Px
        P = np.zeros((self.nw, self.nw)) if out is None else out
        P[self._pr, self._pc] = Px
        P[self._pc, self._pr] = Px
        return P

    @abstractmethod
    def solve(
        self,
        Px: np.ndarray,
        q: np.ndarray,
        lc: np.ndarray,
        uc: np.ndarray,
        w0: np.ndarray | None = None,
        lam_w0: np.ndarray | None = None,
        lam_c0: np.ndarray | None = None,
    ) -> QPResult:
        """Solve with new values; ``w0``/``lam_*0`` warm-start when given."""


class OSQPBackend(QPBackend):
    """OSQP (operator-splitting ADMM) on the sparse matrices; simple bounds become rows."""

    def __init__(self, P_pattern, C, lw, uw, options) -> None:
        super().__init__(P_pattern, C, lw, uw, options)
        import osqp

        self._bounded = np.flatnonzero(np.isfinite(self.lw) | np.isfinite(self.uw))
        E = sp.csc_matrix((np.ones(len(self._bounded)), (np.arange(len(self._bounded)), self._bounded)), shape=(len(self._bounded), self.nw))
        self._A = sp.vstack([self.C, E], format="csc")
        self._l = np.concatenate([np.full(self.nc, -np.inf), self.lw[self._bounded]])
        self._u = np.concatenate([np.full(self.nc, np.inf), self.uw[self._bounded]])
        settings = dict(verbose=False, eps_abs=1e-6, eps_rel=1e-6, polishing=True, warm_starting=True, max_iter=20000)
        settings.update(self.options)
        self._osqp = osqp.OSQP()
        P0 = self.P_pattern.copy()
        P0.data = np.ones_like(P0.data)  # placeholder values; replaced before each solve
        self._osqp.setup(P=P0, q=np.zeros(self.nw), A=self._A, l=np.maximum(self._l, -1e30), u=np.minimum(self._u, 1e30), **settings)
        self._y = np.zeros(self._A.shape[0])

    def solve(self, Px, q, lc, uc, w0=None, lam_w0=None, lam_c0=None) -> QPResult:
        l, u = self._l, self._u
        l[: self.nc], u[: self.nc] = lc, uc
        self._osqp.update(Px=Px, q=q, l=l, u=u)
        if w0 is not None:
            y = self._y
            y[: self.nc] = 0.0 if lam_c0 is None else lam_c0
            y[self.nc :] = 0.0 if lam_w0 is None else lam_w0[self._bounded]
            self._osqp.warm_start(x=w0, y=y)
        else:  # a cold start: OSQP would otherwise reuse its last iterate
            self._osqp.warm_start(x=np.zeros(self.nw), y=np.zeros(self._A.shape[0]))
        res = self._osqp.solve(raise_error=False)
        raw = str(res.info.status)
        s = raw.lower()
        if s == "solved":
            status = "solved"
        elif "inaccurate" in s and "infeasible" not in s:
            status = "inaccurate"
        elif "infeasible" in s:
            status = "infeasible"
        elif "maximum iterations" in s:
            status = "max_iter"
        else:
            status = "failed"
        x = np.asarray(res.x, float) if res.x is not None else np.full(self.nw, np.nan)
        y = np.asarray(res.y, float) if res.y is not None else np.zeros(self._A.shape[0])
        lam_w = np.zeros(self.nw)
        lam_w[self._bounded] = y[self.nc :]
        return QPResult(x, lam_w, y[: self.nc].copy(), status, raw, int(res.info.iter))


class DAQPBackend(QPBackend):
    """DAQP (dual active-set, dense); warm-started from the shifted primal plan."""

    dense = True

    _FLAGS = {1: "solved", 2: "solved", -1: "infeasible", -4: "max_iter"}

    def __init__(self, P_pattern, C, lw, uw, options) -> None:
        super().__init__(P_pattern, C, lw, uw, options)
        import daqp

        self._daqp = daqp
        self._P = np.zeros((self.nw, self.nw))
        self._Cd = np.ascontiguousarray(self.C.toarray())
        self._bu = np.concatenate([self.uw, np.zeros(self.nc)])
        self._bl = np.concatenate([self.lw, np.zeros(self.nc)])
        self._bu[~np.isfinite(self._bu)] = 1e30
        self._bl[~np.isfinite(self._bl)] = -1e30
        self._settings = dict(primal_tol=1e-8, iter_limit=10000)
        self._settings.update(self.options)

    def solve(self, Px, q, lc, uc, w0=None, lam_w0=None, lam_c0=None) -> QPResult:
        P = self.dense_P(Px, self._P)
        self._bu[self.nw :] = np.minimum(uc, 1e30)
        self._bl[self.nw :] = np.maximum(lc, -1e30)
        kw = dict(self._settings)
        if w0 is not None:
            kw["primal_start"] = np.ascontiguousarray(w0, dtype=float)
        x, _, flag, info = self._daqp.solve(P, q, self._Cd, self._bu, self._bl, **kw)
        flag = int(flag)
        status = self._FLAGS.get(flag, "failed")
        lam = np.asarray(info["lam"], float)
        x = np.asarray(x, float)
        return QPResult(x, lam[: self.nw].copy(), lam[self.nw :].copy(), status, f"exitflag {flag}", int(info["iterations"]))


class ProxQPBackend(QPBackend):
    """proxsuite's dense ProxQP (primal-dual proximal augmented Lagrangian) with box constraints."""

    dense = True

    def __init__(self, P_pattern, C, lw, uw, options) -> None:
        super().__init__(P_pattern, C, lw, uw, options)
        from proxsuite import proxqp

        self._proxqp = proxqp
        self._qp = proxqp.dense.QP(self.nw, 0, self.nc, True)
        s = self._qp.settings
        s.eps_abs = self.options.pop("eps_abs", 1e-8)
        s.eps_rel = self.options.pop("eps_rel", 0.0)
        s.verbose = False
        s.max_iter = self.options.pop("max_iter", 10000)
        for k, v in self.options.items():
            setattr(s, k, v)
        self._Cd = self.C.toarray()
        self._P = np.zeros((self.nw, self.nw))
        self._lw = np.maximum(self.lw, -1e20)
        self._uw = np.minimum(self.uw, 1e20)
        self._initialized = False

    def solve(self, Px, q, lc, uc, w0=None, lam_w0=None, lam_c0=None) -> QPResult:
        P = self.dense_P(Px, self._P)
        lc, uc = np.maximum(lc, -1e20), np.minimum(uc, 1e20)
        if not self._initialized:
            self._qp.init(P, q, None, None, self._Cd, lc, uc, self._lw, self._uw)
            self._initialized = True
        else:
            self._qp.update(H=P, g=q, l=lc, u=uc)
        if w0 is not None:
            # primal guess only: shifted multipliers of the rows made ProxQP stall or report
            # infeasibility on always-feasible soft problems (proxsuite 0.8)
            self._qp.settings.initial_guess = self._proxqp.InitialGuess.WARM_START
            self._qp.solve(np.asarray(w0, float), None, None)
        else:
            self._qp.settings.initial_guess = self._proxqp.InitialGuess.NO_INITIAL_GUESS
            self._qp.solve()
        r = self._qp.results
        st = r.info.status
        out = self._proxqp.QPSolverOutput
        status = {
            out.PROXQP_SOLVED: "solved",
            out.PROXQP_MAX_ITER_REACHED: "max_iter",
            out.PROXQP_PRIMAL_INFEASIBLE: "infeasible",
            out.PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE: "infeasible",
            out.PROXQP_DUAL_INFEASIBLE: "failed",
        }.get(st, "failed")
        z = np.asarray(r.z, float)
        lam_w = z[self.nc :].copy() if z.size > self.nc else np.zeros(self.nw)
        return QPResult(np.array(r.x, float), lam_w, z[: self.nc].copy(), status, str(st), int(r.info.iter))


class ConicBackend(QPBackend):
    """Any CasADi ``conic`` plugin (``conic:qpoases``, ``conic:osqp``, ``conic:hpipm`` ...).

    Note: ``qrqp`` has reported success on wrong answers; the MPC's feasibility check
    (``MPC.violation``) catches constraint violations but not sub-optimality.
    """

    def __init__(self, P_pattern, C, lw, uw, options, plugin: str = "qpoases") -> None:
        super().__init__(P_pattern, C, lw, uw, options)
        import casadi as ca

        self._ca = ca
        Pu = self.P_pattern
        full = (Pu + sp.triu(Pu, 1).T).tocsc()
        full.sort_indices()
        self._full_sp = ca.Sparsity(self.nw, self.nw, full.indptr.tolist(), full.indices.tolist())
        Cs = self.C.tocsc()
        Cs.sort_indices()
        self._C_sp = ca.Sparsity(self.nc, self.nw, Cs.indptr.tolist(), Cs.indices.tolist())
        self._C = ca.DM(self._C_sp, Cs.data)
        # index map: values of the full pattern from the upper-triangle values
        fc = full.tocoo()
        order = np.lexsort((fc.row, fc.col))
        r, c = np.minimum(fc.row[order], fc.col[order]), np.maximum(fc.row[order], fc.col[order])
        lookup = {(int(a), int(b)): i for i, (a, b) in enumerate(zip(self._pr, self._pc))}
        self._full_from_triu = np.array([lookup[(int(a), int(b))] for a, b in zip(r, c)], dtype=int)
        opts: dict[str, Any] = {"error_on_fail": False}
        defaults = {
            "qpoases": {"printLevel": "none"},
            "osqp": {"osqp": {"verbose": False, "eps_abs": 1e-6, "eps_rel": 1e-6, "polishing": True}, "warm_start_primal": True},
            "proxqp": {"proxqp": {"eps_abs": 1e-8}, "warm_start_primal": True},
            "highs": {"highs": {"output_flag": False}},
            "qrqp": {"print_iter": False, "print_header": False, "print_info": False},
        }
        opts.update(defaults.get(plugin, {}))
        opts.update(self.options)
        self._solver = ca.conic("mpc_qp", plugin, {"h": self._full_sp, "a": self._C_sp}, opts)
        self._lw = ca.DM(self.lw)
        self._uw = ca.DM(self.uw)

    def solve(self, Px, q, lc, uc, w0=None, lam_w0=None, lam_c0=None) -> QPResult:
        ca = self._ca
        h = ca.DM(self._full_sp, Px[self._full_from_triu])
        args = dict(h=h, g=q, a=self._C, lba=lc, uba=uc, lbx=self._lw, ubx=self._uw)
        if w0 is not None:
            args["x0"] = w0
            if lam_w0 is not None:
                args["lam_x0"] = lam_w0
            if lam_c0 is not None:
                args["lam_a0"] = lam_c0
        sol = self._solver(**args)
        stats = self._solver.stats()
        raw = str(stats.get("return_status", stats.get("success")))
        ok = bool(stats.get("success", False))
        low = raw.lower()
        if ok:
            status = "solved"
        elif "infeas" in low:
            status = "infeasible"
        elif "iter" in low:
            status = "max_iter"
        else:
            status = "failed"
        it = stats.get("iter_count", stats.get("n_iter", -1))
        return QPResult(
            np.asarray(sol["x"]).ravel(),
            np.asarray(sol["lam_x"]).ravel(),
            np.asarray(sol["lam_a"]).ravel(),
            status,
            raw,
            int(it) if it is not None else -1,
        )


class HPIPMBackend(ConicBackend):
    """HPIPM (Riccati-based interior point for OCP-structured QPs) through CasADi ``conic``.

    Needs the sparse form without slacks: the variables and rows are permuted into HPIPM's
    stage order ``[u0, x1, u1, ..., x_N]`` / ``[gap0, ineq0, gap1, ineq1, ...]`` with the
    dynamics rows written ``A x_k + B u_k - x_{k+1} = 0`` (the measured ``x0`` enters the
    first gap's bound, so stage 0 has no state: ``nx[0] = 0``).
    """

    def __init__(self, P_pattern, C, lw, uw, options, structure=None) -> None:
        if structure is None:
            raise InputError("solver 'hpipm' needs the sparse form (condensed=False) and hard constraints (no soft=)")
        vp = np.argsort(structure["var_key"], kind="stable")  # new order -> old index
        rp = np.argsort(structure["row_key"], kind="stable")
        sign = np.ones(C.shape[0])
        sign[: structure["n_dyn"]] = -1.0  # x_{k+1} - A x_k - B u_k  ->  A x_k + B u_k - x_{k+1}
        self._vp, self._rp, self._sign = vp, rp, sign[rp]
        self._vinv = np.argsort(vp)
        self._rinv = np.argsort(rp)
        Pp = sp.csc_matrix(P_pattern)
        Pfull = (Pp + sp.triu(Pp, 1).T).tocsc()[vp][:, vp]
        Pperm = sp.triu(Pfull, format="csc")
        Pperm.sort_indices()
        Cp = (sp.diags(sign) @ sp.csc_matrix(C)).tocsr()[rp].tocsc()[:, vp]
        opts = {"N": structure["N"], "nx": structure["nx"], "nu": structure["nu"] + [0], "ng": structure["ng"], "inf": 1e6}
        # CasADi hands HPIPM every bound, infinite ones replaced by ``inf``: with its default
        # 1e8 the interior point stalls at tolerances below 1e-7 (measured); 1e6 state/command
        # units still means "unbounded" for task-space motion and converges to 1e-9.
        tol = 1e-9  # HPIPM residual tolerances (stationarity, equality, inequality, complementarity)
        opts["hpipm"] = {"iter_max": 1000, "res_g_max": tol, "res_b_max": tol, "res_d_max": tol, "res_m_max": tol, "warm_start": 1}
        opts.update(options)
        # map of the original upper-triangle values onto the permuted upper triangle
        Po = sp.csc_matrix(P_pattern)
        Po.sort_indices()
        tag = Po.copy()
        tag.data = np.arange(1, Po.nnz + 1, dtype=float)
        tag_full = (tag + sp.triu(tag, 1).T).tocsc()[vp][:, vp]
        tag_up = sp.triu(tag_full, format="csc")
        tag_up.sort_indices()
        self._pmap = tag_up.data.astype(int) - 1
        super().__init__(Pperm, Cp, lw[vp], uw[vp], opts, plugin="hpipm")

    def solve(self, Px, q, lc, uc, w0=None, lam_w0=None, lam_c0=None) -> QPResult:
        s = self._sign
        lo, up = lc[self._rp] * s, uc[self._rp] * s
        lo, up = np.where(s > 0, lo, up), np.where(s > 0, up, lo)  # a flipped row swaps its bounds
        res = super().solve(
            Px[self._pmap], q[self._vp], lo, up,
            None if w0 is None else w0[self._vp],
            None if lam_w0 is None else lam_w0[self._vp],
            None if lam_c0 is None else lam_c0[self._rp] * s,
        )  # fmt: skip
        return QPResult(res.w[self._vinv], res.lam_w[self._vinv], (res.lam_c * s)[self._rinv], res.status, res.raw_status, res.iterations)


_DIRECT = {"osqp": OSQPBackend, "daqp": DAQPBackend, "proxqp": ProxQPBackend, "hpipm": HPIPMBackend}
#: CasADi conic plugins that load with casadi 3.8.2 here (DESIGN.md); hpipm needs OCP
#: structure options and fatrop/superscs are not QP solvers for this use.
CONIC_PLUGINS = ("osqp", "proxqp", "qpoases", "qrqp", "highs", "daqp")


def solver_names() -> list[str]:
    """Names accepted by :func:`make_backend`."""
    return list(_DIRECT) + [f"conic:{p}" for p in CONIC_PLUGINS] + [p for p in CONIC_PLUGINS if p not in _DIRECT]


def backend_class(name: str) -> tuple[type[QPBackend], dict[str, Any]]:
    """Backend class and extra constructor arguments for a solver name."""
    if name in _DIRECT:
        return _DIRECT[name], {}
    plugin = name[len("conic:") :] if name.startswith("conic:") else name
    if plugin in CONIC_PLUGINS:
        return ConicBackend, {"plugin": plugin}
    raise UnknownNameError("QP solver", name, solver_names())


def make_backend(name: str, P_pattern, C, lw, uw, options: dict[str, Any] | None = None, structure: dict | None = None) -> QPBackend:
    """Build the backend ``name`` (see :func:`solver_names`) for a fixed QP structure
    (``structure``: the stage layout of the sparse form, used by ``hpipm``)."""
    cls, extra = backend_class(name)
    if cls is HPIPMBackend:
        extra = {"structure": structure}
    try:
        return cls(P_pattern, C, lw, uw, dict(options or {}), **extra)
    except (TypeError, AttributeError) as exc:  # unknown settings land here
        raise InputError(f"solver {name!r}: bad option ({exc})") from None
