"""Receding-horizon tracking of a Reference: linear MPC built symbolically in CasADi.

At step ``t`` with measured state ``x``, the MPC solves the constrained version of the
tracking problem of eq. (47) over a window of ``T`` steps (``T = horizon``):

    min_{u_0..u_{T-2}}  sum_{k=0}^{T-1} (x_k - mu_{t+k})' Q_{t+k} (x_k - mu_{t+k}) + sum_k u_k' R u_k
                        + slack penalties
    s.t.  x_0 = x,  x_{k+1} = A x_k + B u_k                                   (eq. 46)
          u_min <= u_k <= u_max,  x_min <= x_k <= x_max (k >= 1),
          lower <= G x_k + H u_k <= upper  (LinearConstraint),

applies ``u_0`` and keeps the plan. Without active constraints this is exactly the LQT
problem on ``reference[t:t+T]`` (batch solution eq. 50), so the MPC plan equals
``lqt(system, reference[t:t+T], R, x)``. Past the end of the reference the last step's
target and precision are repeated.

The QP is formulated ONCE per horizon shape as a CasADi SX function of the parameters
``p = [x0, mu_window, Q_window]``; a solve evaluates that function (no graph building) and
hands the numbers to the chosen solver. Two forms:

- ``condensed=True``: the states are eliminated through eq. (48), ``w = [u, slacks]``;
  the Hessian ``2 (S_u' Q_s S_u + R_s)`` (eq. 49) is computed by a backward recursion over
  the window (O(T^2 n^2 m) operations instead of the dense product). Small dense QP: best
  for active-set solvers (DAQP) and dense ProxQP.
- ``condensed=False``: states stay variables with the dynamics as equality rows,
  ``w = [u, x_1..x_{T-1}, slacks]``; the Hessian is block-diagonal with the precisions as
  its entries. Sparse QP: best for OSQP; HPIPM gets the same QP permuted into stage order.

The commands are scaled inside the QP (``v = |B_j| u_j`` per column of B) so that the
sparse form stays well conditioned at small ``dt``; plans and bounds are in command units.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np
import scipy.sparse as sp

from .._validation import as_array
from ..exceptions import InputError, SolverError
from ..qp import QPProblem, QPResult, QPSolver, make_solver, solver_class
from ..qp.problem import dense_from_upper
from ..reference import Reference
from .linear_constraint import LinearConstraint, soft_weights
from .lqt import control_weights
from .system import Integrator, LinearSystem


def _bounds(value: Any, size: int, name: str, default: float) -> np.ndarray:
    if value is None:
        return np.full(size, default)
    arr = as_array(value, name)
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise InputError(f"{name}: expected a scalar or shape ({size},), got {arr.shape}")
    if np.isnan(arr).any():
        raise InputError(f"{name}: NaN entry")
    return arr


_DERIVATIVES = ("position", "velocity", "acceleration", "jerk", "snap")


def integrator_limits(system: Integrator, **limits: float | np.ndarray) -> dict[str, np.ndarray]:
    """Symmetric limits on the derivatives of a multi-integrator as MPC bounds.

    ``MPC(sys, 50, R, **integrator_limits(sys, velocity=0.5, acceleration=2.0))`` bounds
    ``|dx| <= 0.5`` through the state and ``|ddx| <= 2`` through the command of a double
    integrator (for a triple integrator the acceleration is a state and the jerk the command).

    Args:
        system: an :class:`~occtrl.control.system.Integrator` of order r and dimension D.
        **limits: ``position``, ``velocity``, ``acceleration``, ``jerk``, ``snap``: a
            bound (> 0) as a scalar or per dimension (D,), in units of the derivative.

    Returns:
        ``x_min, x_max`` (n,) and ``u_min, u_max`` (D,), ``±inf`` where not limited.
    """
    if not isinstance(system, Integrator):
        raise InputError(f"integrator_limits: expected an Integrator, got {type(system).__name__}")
    D, r = system.dim, system.order
    x_max = np.full(system.n, np.inf)
    u_max = np.full(D, np.inf)
    for name, value in limits.items():
        if name not in _DERIVATIVES[: r + 1]:
            raise InputError(f"integrator_limits: {name!r} is not a derivative of an order-{r} integrator; use one of {list(_DERIVATIVES[: r + 1])}")
        v = np.broadcast_to(np.asarray(value, float), (D,))
        if not (v > 0).all():
            raise InputError(f"integrator_limits: {name} must be positive, got {value}")
        i = _DERIVATIVES.index(name)
        if i < r:
            x_max[i * D : (i + 1) * D] = v
        else:
            u_max[:] = v
    return {"x_min": -x_max, "x_max": x_max, "u_min": -u_max, "u_max": u_max}


class _QPStructure:
    """The symbolic QP of one horizon shape, and the index maps of its blocks.

    Built once; holds the CasADi function ``p -> (P values, q, row offsets)``, the constant
    constraint matrix and bounds, and the maps that shift a solution by one step (warm
    start).
    """

    def __init__(
        self,
        A: np.ndarray,
        B: np.ndarray,
        T: int,
        R: np.ndarray,
        u_min: np.ndarray,
        u_max: np.ndarray,
        constraints: list[LinearConstraint],
        condensed: bool,
        dense_P: bool = False,
    ) -> None:
        n, m = B.shape
        N = T - 1
        self.n, self.m, self.T, self.N = n, m, T, N
        # The QP variables are scaled commands v = c * u with c the column norms of B (for a
        # double integrator with dt = 0.01, c = 0.01): without it the sparse form is so badly
        # conditioned that OSQP hits its iteration limit on plain velocity-limited tracking.
        c = np.linalg.norm(B, axis=0)
        c = np.where(c > 0, c, 1.0)
        self.u_scale = c
        B = B / c
        R = R / np.multiply.outer(c, c)  # (m, m) or per step (T-1, m, m)
        u_min, u_max = u_min * c, u_max * c
        As, Bs = ca.sparsify(ca.DM(A)), ca.sparsify(ca.DM(B))
        x0 = ca.SX.sym("x0", n)
        mu = ca.SX.sym("mu", n, T)  # column k = target of window step k
        Qp = ca.SX.sym("Q", n * n, T)  # column k = Q_k (symmetric, so row/column-major agree)
        Qs = [ca.reshape(Qp[:, k], n, n) for k in range(T)]
        self.np = n + n * T + n * n * T
        p = ca.vertcat(x0, ca.vec(mu), ca.vec(Qp))

        U = ca.SX.sym("u", m, N)
        var_blocks: list[tuple[ca.SX, int, int]] = [(U, 0, N)]  # (symbols, group, steps)
        if condensed:
            xs = [x0]
            for k in range(N):
                xs.append(ca.mtimes(As, xs[-1]) + ca.mtimes(Bs, U[:, k]))
            X = None
        else:
            X = ca.SX.sym("x", n, N)
            xs = [x0] + [X[:, k] for k in range(N)]
            var_blocks.append((X, 1, N))

        # ---- constraint rows, as blocks per (group, step) for the warm-start shift
        rows: list[ca.SX] = []
        lbs: list[np.ndarray] = []
        ubs: list[np.ndarray] = []
        row_tags: list[tuple[int, int, int]] = []  # (group, step, size)
        row_stage: list[tuple[int, int, int]] = []  # (stage k, 0 dynamics | 1 inequality, size)
        slack_cost_lin: list[ca.SX] = []
        slack_cost_quad: list[ca.SX] = []
        slacks: list[ca.SX] = []
        slack_w2: list[float] = []
        group = 0
        if not condensed:  # dynamics as equalities (eq. 46): x_{k+1} - A x_k - B u_k = 0
            for k in range(N):
                rows.append(xs[k + 1] - ca.mtimes(As, xs[k]) - ca.mtimes(Bs, U[:, k]))
                lbs.append(np.zeros(n))
                ubs.append(np.zeros(n))
                row_tags.append((group, k, n))
                row_stage.append((k, 0, n))
            group += 1
        self.groups: list[str] = []
        self._soft_groups: list[tuple[str, int]] = []
        for c in constraints:
            steps = range(1, N + 1) if c.H is None else range(N)
            G = None if c.G is None else ca.sparsify(ca.DM(c.G))
            Hc = None if c.H is None else ca.sparsify(ca.DM(c.H / self.u_scale))
            has_up, has_lo = np.isfinite(c.upper), np.isfinite(c.lower)
            if not (has_up | has_lo).any():
                continue
            if c.soft is not None:
                S = ca.SX.sym(f"s{group}", c.rows, len(steps))
                slacks.append(S)
                w1, w2 = c.soft
                slack_cost_lin.append(w1 * ca.sum1(ca.vec(S)))
                slack_cost_quad.append(w2 * ca.sumsqr(S))
                slack_w2.append(w2)
                self._soft_groups.append((c.name, len(var_blocks)))
                var_blocks.append((S, 100 + group, len(steps)))
            for j, k in enumerate(steps):
                e = 0
                if G is not None:
                    e = e + ca.mtimes(G, xs[k])
                if Hc is not None:
                    e = e + ca.mtimes(Hc, U[:, k])
                e = ca.SX(e)
                if c.soft is None:
                    keep = has_up | has_lo
                    rows.append(e[np.flatnonzero(keep).tolist()])
                    lbs.append(c.lower[keep])
                    ubs.append(c.upper[keep])
                    row_tags.append((group, j, int(keep.sum())))
                    row_stage.append((k, 1, int(keep.sum())))
                else:
                    s = slacks[-1][:, j]
                    iu, il = np.flatnonzero(has_up).tolist(), np.flatnonzero(has_lo).tolist()
                    rows.append(ca.vertcat(e[iu] - s[iu], e[il] + s[il]))
                    lbs.append(np.concatenate([np.full(len(iu), -np.inf), c.lower[il]]))
                    ubs.append(np.concatenate([c.upper[iu], np.full(len(il), np.inf)]))
                    row_tags.append((group, j, len(iu) + len(il)))
                    row_stage.append((k, 1, len(iu) + len(il)))
            self.groups.append(c.name)
            group += 1

        w = ca.vertcat(*[ca.vec(b) for b, _, _ in var_blocks])
        self.nw = w.numel()
        self.nu = N * m
        # stage structure of the sparse form (for OCP solvers such as HPIPM): variable
        # u_k -> (k, 1), x_k -> (k, 0); rows as recorded; slacks have no stage
        self.structure = None
        if not condensed and not slacks:
            vkey = np.concatenate([np.repeat(2 * np.arange(N) + 1, m), np.repeat(2 * np.arange(1, N + 1), n)])
            rkey = np.concatenate([np.full(size, 2 * k + kind) for k, kind, size in row_stage]) if row_stage else np.zeros(0, int)
            ng = np.zeros(N + 1, int)
            for k, kind, size in row_stage:
                if kind == 1:
                    ng[k] += size
            self.structure = dict(N=N, nx=[0] + [n] * N, nu=[m] * N, ng=ng.tolist(), var_key=vkey, row_key=rkey, n_dyn=N * n)

        # ---- cost (eq. 47): tracking + control + slack penalties
        J = 0
        for k in range(1, T):
            e = xs[k] - mu[:, k]
            J += ca.dot(e, ca.mtimes(Qs[k], e))
        Rk = [ca.DM(R[k] if R.ndim == 3 else R) for k in range(N)]
        for k in range(N):
            J += ca.dot(U[:, k], ca.mtimes(Rk[k], U[:, k]))
        for s_lin, s_quad in zip(slack_cost_lin, slack_cost_quad):
            J += s_lin + s_quad
        zero_w = ca.DM.zeros(self.nw)
        q = ca.substitute(ca.gradient(J, w), w, zero_w)
        if condensed:
            P = self._condensed_hessian(A, B, R, Qs, N, slacks, slack_w2)
        else:
            P = ca.hessian(J, w)[0]
        Pu = ca.triu(ca.SX(P))

        # ---- constraints: C w + offset(p), C constant for a time-invariant system
        g = ca.vertcat(*rows) if rows else ca.SX(0, 1)
        self.nc = g.numel()
        Cs = ca.jacobian(g, w)
        if ca.depends_on(Cs, p):
            raise InputError("MPC: constraint matrix depends on the parameters (time-varying system?)")
        offset = ca.substitute(g, w, zero_w)
        Cf = ca.Function("C", [], [Cs])
        Cdm = ca.DM(Cf()["o0"])
        self.C = _to_scipy(Cdm, self.nc, self.nw)
        self.lc0 = np.concatenate(lbs) if lbs else np.zeros(0)
        self.uc0 = np.concatenate(ubs) if ubs else np.zeros(0)
        self.P_pattern = _pattern_to_scipy(Pu.sparsity())
        # dense solvers get the full matrix written in place (column-major = row-major for a
        # symmetric matrix), sparse ones the upper-triangle values in CSC order
        Pout = ca.densify(ca.SX(P)) if dense_P else Pu.nz[:]
        self.dense_P = dense_P
        self.function = ca.Function("mpc_qp", [p], [Pout, ca.densify(q), ca.densify(offset)], ["p"], ["P", "q", "offset"])
        self.nP = Pu.nnz()

        # ---- simple bounds on w: u box, slacks >= 0
        lw = np.full(self.nw, -np.inf)
        uw = np.full(self.nw, np.inf)
        lw[: self.nu] = np.tile(u_min, N)
        uw[: self.nu] = np.tile(u_max, N)
        start = 0
        self._slack_slices: list[tuple[str, slice]] = []
        soft_iter = iter(self._soft_groups)
        for bi, (b, _, _) in enumerate(var_blocks):
            size = b.numel()
            if bi >= (1 if condensed else 2):
                lw[start : start + size] = 0.0
                name, _ = next(soft_iter)
                self._slack_slices.append((name, slice(start, start + size)))
            start += size
        self.lw, self.uw = lw, uw

        # ---- warm-start shift maps: block (group, k) <- (group, min(k + 1, last))
        self.shift_w = _shift_index([(b.size1(), steps) for b, _, steps in var_blocks])
        self.shift_c = _shift_rows(row_tags)
        self.x_slice = None if condensed else slice(self.nu, self.nu + N * n)

    @staticmethod
    def _condensed_hessian(A, B, R, Qs, N, slacks, slack_w2) -> ca.SX:
        """``2 (S_u' Q_s S_u + R_s)`` (eq. 49-50) by a backward recursion, plus the slacks.

        With ``G_{t,k} = A^{t-1-k} B`` the block ``(j, k)``, ``j >= k``, of ``S_u' Q_s S_u`` is
        ``B' Z_{j+1,k}`` where ``Z_{t,k} = Q_t G_{t,k} + A' Z_{t+1,k}`` runs backward from
        ``t = N``: O(N^2 n^2 m) operations, each block computed once.
        """
        n, m = B.shape
        Apow = [np.eye(n)]
        for _ in range(N):
            Apow.append(A @ Apow[-1])
        At = ca.sparsify(ca.DM(A.T))
        Bt = ca.sparsify(ca.DM(B.T))
        blocks = [[None] * N for _ in range(N)]
        for k in range(N):
            Z = None
            for t in range(N, k, -1):
                G = ca.sparsify(ca.DM(Apow[t - 1 - k] @ B))
                term = ca.mtimes(Qs[t], G)
                Z = term if Z is None else term + ca.mtimes(At, Z)
                blocks[t - 1][k] = ca.mtimes(Bt, Z)
        rows = []
        for j in range(N):
            row = []
            for k in range(N):
                if j > k:
                    row.append(2 * blocks[j][k])
                elif j == k:
                    row.append(2 * (blocks[j][k] + ca.DM(R[j] if R.ndim == 3 else R)))
                else:
                    row.append(2 * blocks[k][j].T)
            rows.append(ca.horzcat(*row))
        Puu = ca.vertcat(*rows)
        if not slacks:
            return Puu
        diag = np.concatenate([np.full(s.numel(), 2.0 * w2) for s, w2 in zip(slacks, slack_w2)])
        return ca.diagcat(Puu, ca.SX(ca.diag(ca.DM(diag))))


def _to_scipy(M: ca.DM, rows: int, cols: int) -> sp.csc_matrix:
    spm = M.sparsity()
    colind, row = np.array(spm.colind()), np.array(spm.row())
    return sp.csc_matrix((np.array(M.nonzeros(), float), row, colind), shape=(rows, cols))


def _pattern_to_scipy(spm: ca.Sparsity) -> sp.csc_matrix:
    colind, row = np.array(spm.colind()), np.array(spm.row())
    return sp.csc_matrix((np.ones(len(row)), row, colind), shape=(spm.size1(), spm.size2()))


def _shift_index(blocks: list[tuple[int, int]]) -> np.ndarray:
    """Index map shifting each block of ``steps`` columns (``rows`` tall) by one column."""
    out = []
    start = 0
    for rows, steps in blocks:
        cols = np.minimum(np.arange(steps) + 1, steps - 1)
        out.append(start + (cols[:, None] * rows + np.arange(rows)[None]).ravel())
        start += rows * steps
    return np.concatenate(out) if out else np.zeros(0, int)


def _shift_rows(tags: list[tuple[int, int, int]]) -> np.ndarray:
    """Shift map of constraint rows tagged ``(group, step, size)`` in order."""
    starts: dict[tuple[int, int], tuple[int, int]] = {}
    pos = 0
    for g, k, size in tags:
        starts[(g, k)] = (pos, size)
        pos += size
    out = np.arange(pos)
    for (g, k), (s, size) in starts.items():
        nxt = starts.get((g, k + 1))
        if nxt is not None and nxt[1] == size:
            out[s : s + size] = np.arange(nxt[0], nxt[0] + size)
    return out


class MPC:
    """Linear model predictive control tracking a :class:`~occtrl.reference.Reference`.

    Args:
        system: time-invariant :class:`~occtrl.control.system.LinearSystem` (n states, m commands).
        horizon: window length T in steps (T states including the measured one, T-1
            commands); the same T as ``lqt`` on ``reference[t:t+T]``.
        R: control weight: scalar, (m, m), or per window step (T-1, m, m); positive
            definite, in cost per squared command unit (as in ``lqt``).
        u_min, u_max: command bounds, scalar or (m,) (``±inf`` for none); hard.
        x_min, x_max: state bounds on the predicted states, scalar or (n,); ``±inf``
            entries are dropped (e.g. bound only the velocities of a double integrator).
        constraints: general rows ``lower <= G x_k + H u_k <= upper``
            (:class:`~occtrl.control.linear_constraint.LinearConstraint`, each hard or soft).
        soft: slack weights for the state bounds ``x_min/x_max`` (None: hard); a quadratic
            weight or ``(linear, quadratic)``, see
            :func:`~occtrl.control.linear_constraint.soft_weights`.
        solver: ``"osqp"``, ``"daqp"``, ``"proxqp"`` (called directly), ``"hpipm"``
            (sparse form, hard constraints only) or ``"conic:<plugin>"`` / a plugin name
            (``"qpoases"``, ``"highs"``) through CasADi's ``conic``.
        condensed: True (eliminate the states), False (sparse, states as variables), or
            None to pick per solver (condensed for dense solvers, sparse for OSQP).
        warm_start: start each solve from the previous plan shifted by one step.
        on_failure: ``"raise"`` a :class:`~occtrl.exceptions.SolverError` when the QP is not
            solved (infeasible, iteration limit), or ``"previous"`` to apply the next command
            of the last good plan and record the status.
        solver_options: settings passed to the solver (its own names).

    Attributes (after :meth:`solve`):
        plan_x: predicted states (T, n), ``plan_x[0]`` the measured state.
        plan_u: planned commands (T-1, m); ``plan_u[0]`` was returned.
        status: ``"solved"``, ``"inaccurate"``, ``"infeasible"``, ``"max_iter"`` or ``"failed"``.
        solver_status: the solver's own status.
        iterations: solver iterations of the last solve.
        solve_time: wall time of the last :meth:`solve` in seconds (parameters, QP, plan).
        qp_time: wall time in the QP solver alone, seconds.
        violation: largest violation of a hard constraint by the QP solution (solver
            tolerance); the returned plan is then clipped to ``u_min/u_max``.
        slack: largest slack used by a soft constraint in the plan (0 when all hold).
    """

    def __init__(
        self,
        system: LinearSystem,
        horizon: int,
        R: float | np.ndarray,
        u_min: float | np.ndarray | None = None,
        u_max: float | np.ndarray | None = None,
        x_min: float | np.ndarray | None = None,
        x_max: float | np.ndarray | None = None,
        constraints: Sequence[LinearConstraint] = (),
        soft: float | tuple[float, float] | None = None,
        solver: str = "osqp",
        condensed: bool | None = None,
        warm_start: bool = True,
        on_failure: str = "raise",
        solver_options: dict[str, Any] | None = None,
    ) -> None:
        if not isinstance(system, LinearSystem):
            raise InputError(f"system: expected a LinearSystem, got {type(system).__name__}")
        if system.time_varying:
            raise InputError("MPC: the system must be time-invariant (one A, B)")
        if int(horizon) != horizon or horizon < 2:
            raise InputError(f"horizon must be an integer >= 2, got {horizon}")
        if on_failure not in ("raise", "previous"):
            raise InputError(f"on_failure must be 'raise' or 'previous', got {on_failure!r}")
        n, m = system.n, system.m
        self.system, self.horizon = system, int(horizon)
        self.R = control_weights(R, m, int(horizon))  # (m, m) or per window step (T-1, m, m)
        self.u_min = _bounds(u_min, m, "u_min", -np.inf)
        self.u_max = _bounds(u_max, m, "u_max", np.inf)
        bad = np.flatnonzero(self.u_min > self.u_max)
        if bad.size:
            raise InputError(f"u_min > u_max at command {bad[0]}: the bounds are infeasible")
        self.x_min = _bounds(x_min, n, "x_min", -np.inf)
        self.x_max = _bounds(x_max, n, "x_max", np.inf)
        self.soft = soft_weights(soft, "soft")
        cons = []
        keep = np.isfinite(self.x_min) | np.isfinite(self.x_max)
        if keep.any():
            cons.append(LinearConstraint.state_box(n, np.flatnonzero(keep).tolist(), self.x_min[keep], self.x_max[keep], soft=self.soft, name="x bounds"))
        for c in constraints:
            if not isinstance(c, LinearConstraint):
                raise InputError(f"constraints: expected LinearConstraint, got {type(c).__name__}")
            c.check(n, m)
            cons.append(c)
        self.constraints = cons
        cls = solver_class(solver)  # raises UnknownNameError with close names
        self.condensed = bool(cls.dense) if condensed is None else bool(condensed)
        self.solver = solver
        self.warm_start = bool(warm_start)
        self.on_failure = on_failure
        self._qp = _QPStructure(
            np.asarray(system.A), np.asarray(system.B), self.horizon, self.R, self.u_min, self.u_max, cons, self.condensed, dense_P=cls.dense
        )
        qp = self._qp
        extra = {} if qp.structure is None else {"structure": qp.structure}
        problem = QPProblem(qp.P_pattern, np.zeros(qp.nw), C=qp.C, l=qp.lc0, u=qp.uc0, lb=qp.lw, ub=qp.uw)  # values set per solve
        # no implicit warm start: the MPC passes its shifted plan (or nothing: a cold start)
        self._backend: QPSolver = make_solver(solver, problem, warm_start=False, options=solver_options, **extra)
        # parameter and result buffers, reused by every solve (CasADi evaluates in place)
        qp = self._qp
        self._p = np.zeros(qp.np)
        self._Px = np.zeros((qp.nw, qp.nw)) if qp.dense_P else np.zeros(qp.nP)
        self._q = np.zeros(qp.nw)
        self._off = np.zeros(qp.nc)
        if qp.x_slice is None:  # condensed: predicted states by eq. (48), x = S^x x0 + S^u u
            A, B = np.asarray(system.A), np.asarray(system.B)
            Sx = np.empty((self.horizon, n, n))
            Sx[0] = np.eye(n)
            for k in range(1, self.horizon):
                Sx[k] = A @ Sx[k - 1]
            Su = np.zeros((self.horizon, n, qp.N, m))
            for k in range(1, self.horizon):
                for j in range(k):
                    Su[k, :, j] = Sx[k - 1 - j] @ B
            self._Sx = Sx.reshape(self.horizon * n, n)
            self._Su = Su.reshape(self.horizon * n, qp.N * m)
        self._buf, self._eval = qp.function.buffer()
        self._buf.set_arg(0, memoryview(self._p))
        self._buf.set_res(0, memoryview(self._Px.reshape(-1)))
        self._buf.set_res(1, memoryview(self._q))
        self._buf.set_res(2, memoryview(self._off))
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Forget the previous plan (no warm start on the next solve)."""
        self._last: QPResult | None = None
        self.plan_x: np.ndarray | None = None
        self.plan_u: np.ndarray | None = None
        self.status: str | None = None
        self.solver_status: str | None = None
        self.iterations = 0
        self.solve_time = float("nan")
        self.qp_time = float("nan")
        self.violation = float("nan")
        self.slack = 0.0

    @property
    def n_variables(self) -> int:
        """Number of QP variables."""
        return self._qp.nw

    @property
    def n_rows(self) -> int:
        """Number of QP constraint rows (simple bounds excluded)."""
        return self._qp.nc

    @property
    def casadi_function(self) -> ca.Function:
        """The CasADi function ``p -> (P upper-triangle values, q, row offsets)`` of the QP."""
        return self._qp.function

    def qp_matrices(self, x: np.ndarray, reference: Reference, t: int = 0) -> dict[str, np.ndarray]:
        """The QP of step ``t`` as dense arrays ``P, q, C, lc, uc, lw, uw`` (for checks).

        The command variables are scaled, ``v = u_scale * u`` (key ``u_scale``, (m,)).
        """
        self._set_parameters(x, reference, t)
        self._eval()
        P = self._Px.copy() if self._qp.dense_P else dense_from_upper(self._qp.P_pattern, self._Px)
        return dict(
            P=P, q=self._q.copy(), C=self._qp.C.toarray(), lc=self._qp.lc0 - self._off, uc=self._qp.uc0 - self._off,
            lw=self._qp.lw.copy(), uw=self._qp.uw.copy(), u_scale=self._qp.u_scale.copy()
        )

    # ------------------------------------------------------------------ solve
    def _set_parameters(self, x: np.ndarray, reference: Reference, t: int) -> None:
        n, T = self.system.n, self.horizon
        if not isinstance(reference, Reference):
            raise InputError(f"reference: expected a Reference, got {type(reference).__name__}")
        if reference.n != n:
            raise InputError(
                f"reference has {reference.n} dimensions but the system state has {n}; "
                f"use reference.embed({n}, dims) to place it in the state"
            )
        if int(t) != t or t < 0:
            raise InputError(f"t must be a non-negative step index, got {t}")
        x = np.asarray(x, dtype=float)
        if x.shape != (n,):
            raise InputError(f"x: expected shape ({n},), got {x.shape}")
        if not np.isfinite(x).all():
            raise InputError(f"x: non-finite state {x}")
        idx = np.minimum(np.arange(int(t), int(t) + T), reference.T - 1)  # pad with the last step
        p = self._p
        p[:n] = x
        p[n : n + n * T] = reference.mu[idx].ravel()
        p[n + n * T :] = reference.Q[idx].ravel()

    def solve(self, x: np.ndarray, reference: Reference, t: int = 0) -> np.ndarray:
        """Plan from state ``x`` at reference step ``t`` and return the first command.

        Args:
            x: measured state (n,).
            reference: Reference with n = system.n dimensions (T_ref steps, any length).
            t: index of the current step in the reference.

        Returns:
            command ``u_0`` (m,). The whole plan is on ``plan_x`` / ``plan_u``.

        Raises:
            SolverError: when the QP is not solved and ``on_failure="raise"``.
        """
        t0 = time.perf_counter()
        self._set_parameters(x, reference, t)
        self._eval()
        qp = self._qp
        lc = qp.lc0 - self._off
        uc = qp.uc0 - self._off
        w0 = lam_w0 = lam_c0 = None
        if self.warm_start and self._last is not None:
            w0 = self._last.x[qp.shift_w]
            lam_w0 = self._last.z_box[qp.shift_w]
            lam_c0 = self._last.z[qp.shift_c]
        t1 = time.perf_counter()
        if qp.dense_P:  # the Hessian buffer is CasADi's output, rewritten before the next solve only
            self._backend.update(P=self._Px, q=self._q, l=lc, u=uc, copy=False)
        else:
            self._backend.update(Px=self._Px, q=self._q, l=lc, u=uc)
        res = self._backend.solve(w0, None, lam_c0, lam_w0)
        self.qp_time = time.perf_counter() - t1
        self.status, self.solver_status, self.iterations = res.status, res.raw_status, res.iterations
        ok = res.status in ("solved", "inaccurate") and np.isfinite(res.x).all()
        if not ok:
            msg = f"MPC step t={t}: QP {res.status} (solver {self.solver}: {res.raw_status})"
            if self.on_failure == "raise":
                self.solve_time = time.perf_counter() - t0
                raise SolverError(msg + "; soften the state constraints (soft=...) to keep running")
            u = self._fallback()
            self.solve_time = time.perf_counter() - t0
            return u
        self._last = res
        w = res.x
        N, m, n = qp.N, self.system.m, self.system.n
        self.plan_u = w[: qp.nu].reshape(N, m) / qp.u_scale
        # the command bounds are simple: project the plan onto them (a move within the
        # solver tolerance, reported in ``violation``), so hard actuator limits hold exactly
        np.clip(self.plan_u, self.u_min, self.u_max, out=self.plan_u)
        if qp.x_slice is None:
            self.plan_x = (self._Sx @ np.asarray(x, float) + self._Su @ self.plan_u.ravel()).reshape(self.horizon, n)
        else:
            self.plan_x = np.vstack([np.asarray(x, float)[None], w[qp.x_slice].reshape(N, n)])
        cw = qp.C @ w
        hard_rows = np.maximum(np.maximum(cw - uc, lc - cw), 0.0)
        hard_w = np.maximum(np.maximum(w - qp.uw, qp.lw - w), 0.0)
        hard_w[: qp.nu] /= np.tile(qp.u_scale, N)  # in command units
        self.violation = float(max(hard_rows.max(initial=0.0), hard_w.max(initial=0.0)))
        self.slack = float(max((w[s].max(initial=0.0) for _, s in qp._slack_slices), default=0.0))
        self.solve_time = time.perf_counter() - t0
        return self.plan_u[0].copy()

    def _fallback(self) -> np.ndarray:
        """Next command of the last good plan (shifted), or zero (clipped to the bounds)."""
        if self.plan_u is not None and len(self.plan_u) > 1:
            self.plan_u = np.vstack([self.plan_u[1:], self.plan_u[-1:]])
            u = self.plan_u[0].copy()
        else:
            u = np.zeros(self.system.m)
        return np.clip(u, self.u_min, self.u_max)

    def __repr__(self) -> str:
        form = "condensed" if self.condensed else "sparse"
        return (
            f"MPC(n={self.system.n}, m={self.system.m}, horizon={self.horizon}, solver={self.solver!r}, {form}, "
            f"variables={self.n_variables}, rows={self.n_rows}, constraints={[c.name for c in self.constraints]})"
        )
