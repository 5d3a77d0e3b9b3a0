"""HPIPM (Riccati-based interior point for OCP-structured QPs) through CasADi ``conic``."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ...exceptions import InputError
from ..problem import QPProblem, upper_triangle
from .conic_solver import ConicSolver


@dataclass(frozen=True)
class OCPStructure:
    """Stage layout of a sparse optimal-control QP (what HPIPM needs).

    Attributes:
        N: number of stages with a command.
        nx: states per stage (N + 1 entries; ``nx[0] = 0`` when the measured state enters
            the first dynamics row's bound).
        nu: commands per stage (N entries).
        ng: general rows per stage (N + 1 entries).
        var_key: (n,) stage sort key of each variable: u_k -> 2k + 1, x_k -> 2k.
        row_key: (m,) sort key of each row of C: dynamics of stage k -> 2k, its inequalities 2k + 1.
        n_dyn: the first ``n_dyn`` rows of C are the dynamics ``x_{k+1} - A x_k - B u_k = 0``.
    """

    N: int
    nx: list[int]
    nu: list[int]
    ng: list[int]
    var_key: np.ndarray
    row_key: np.ndarray
    n_dyn: int


class HpipmSolver(ConicSolver):
    """HPIPM (Frison & Diehl 2020, "HPIPM: a high-performance quadratic programming framework
    for model predictive control", IFAC) on a stage-structured sparse QP.

    The variables and rows are permuted into HPIPM's stage order ``[u0, x1, u1, ..., x_N]`` /
    ``[gap0, ineq0, gap1, ineq1, ...]`` with the dynamics rows written
    ``A x_k + B u_k - x_{k+1} = 0``; values, starts and results are mapped back.

    Args:
        problem: the sparse QP, every row in C (no A).
        structure: its :class:`OCPStructure` (or a mapping of the same fields).
    """

    name = "hpipm"
    structured = True

    def __init__(self, problem: QPProblem, *, structure: OCPStructure | Mapping | None = None, **kwargs) -> None:
        if structure is None:
            raise InputError("solver 'hpipm' needs the sparse form (condensed=False) and hard constraints (no soft=)")
        s = structure if isinstance(structure, OCPStructure) else OCPStructure(**dict(structure))
        if problem.n_eq:
            raise InputError("solver 'hpipm': write the equality rows in C (l = u) in stage order")
        vp = np.argsort(s.var_key, kind="stable")  # new order -> old index
        rp = np.argsort(s.row_key, kind="stable")
        sign = np.ones(problem.n_in)
        sign[: s.n_dyn] = -1.0  # x_{k+1} - A x_k - B u_k  ->  A x_k + B u_k - x_{k+1}
        self._vp, self._rp, self._sign = vp, rp, sign[rp]
        self._vinv, self._rinv = np.argsort(vp), np.argsort(rp)
        self._l_orig, self._u_orig = problem.l.copy(), problem.u.copy()
        Pu = upper_triangle(problem.P) if sp.issparse(problem.P) else upper_triangle(sp.csc_matrix(np.triu(problem.P)))
        tag = Pu.copy()
        tag.data = np.arange(1.0, Pu.nnz + 1)
        tag_up = upper_triangle((tag + sp.triu(tag, 1).T).tocsc()[vp][:, vp])
        self._pmap = tag_up.data.astype(int) - 1  # permuted upper-triangle values from the original ones
        Pp = tag_up.copy()
        Pp.data = Pu.data[self._pmap]
        Cp = (sp.diags(sign) @ sp.csc_matrix(problem.C)).tocsr()[rp].tocsc()[:, vp]
        lo, up = self._rows(problem.l, problem.u)
        permuted = QPProblem(Pp, problem.q[vp], C=Cp, l=lo, u=up, lb=problem.lb[vp], ub=problem.ub[vp])
        # CasADi hands HPIPM every bound, infinite ones replaced by ``inf``: with its default
        # 1e8 the interior point stalls at tolerances below 1e-7 (measured); 1e6 state/command
        # units still means "unbounded" for task-space motion and converges to 1e-9.
        tol = 1e-9  # HPIPM residual tolerances (stationarity, equality, inequality, complementarity)
        opts = {"N": s.N, "nx": list(s.nx), "nu": list(s.nu) + [0], "ng": list(s.ng), "inf": 1e6,
                "hpipm": {"res_g_max": tol, "res_b_max": tol, "res_d_max": tol, "res_m_max": tol, "warm_start": 1}}  # fmt: skip
        kwargs["options"] = {**opts, **dict(kwargs.get("options") or {})}
        super().__init__(permuted, plugin="hpipm", **kwargs)

    def _conic_options(self):
        opts = super()._conic_options()
        opts.setdefault("hpipm", {}).setdefault("iter_max", self.max_iter)
        return opts

    def _rows(self, l, u):
        s = self._sign
        lo, up = np.asarray(l, float)[self._rp] * s, np.asarray(u, float)[self._rp] * s
        return np.where(s > 0, lo, up), np.where(s > 0, up, lo)  # a flipped row swaps its bounds

    def update(self, *, P=None, Px=None, q=None, A=None, b=None, C=None, l=None, u=None, lb=None, ub=None) -> None:
        if A is not None or b is not None or C is not None:
            raise InputError("hpipm.update: the rows are fixed (update P, q, l, u, lb, ub)")
        if P is not None:
            Px = (upper_triangle(P) if sp.issparse(P) else upper_triangle(sp.csc_matrix(np.triu(P)))).data
        if l is not None or u is not None:
            l = self._l_orig if l is None else l
            u = self._u_orig if u is None else u
            self._l_orig, self._u_orig = np.asarray(l, float), np.asarray(u, float)
            l, u = self._rows(l, u)
        super().update(
            Px=None if Px is None else np.asarray(Px, float)[self._pmap], q=None if q is None else np.asarray(q, float)[self._vp],
            l=l, u=u, lb=None if lb is None else np.asarray(lb, float)[self._vp], ub=None if ub is None else np.asarray(ub, float)[self._vp],
        )  # fmt: skip

    def violation(self, x: np.ndarray) -> float:
        return super().violation(np.asarray(x)[self._vp])

    def _violation_and_size(self, x: np.ndarray) -> tuple[float, float]:
        return super()._violation_and_size(np.asarray(x)[self._vp])

    def _solve(self, x0, y0, z0, z_box0):
        s = self._sign
        x, y, z, zb, status, raw, it = super()._solve(
            None if x0 is None else np.asarray(x0)[self._vp], None,
            None if z0 is None else np.asarray(z0)[self._rp] * s,
            None if z_box0 is None else np.asarray(z_box0)[self._vp],
        )  # fmt: skip
        return x[self._vinv], y, (z * s)[self._rinv], zb[self._vinv], status, raw, it
