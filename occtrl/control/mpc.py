"""Receding-horizon tracking of a Reference: linear MPC, its QP defined symbolically in CasADi.

At step ``t`` with measured state ``x``, the MPC solves the constrained version of the
tracking problem of eq. (47) over a window of ``T`` steps (``T = horizon``)::

    min_{u_0..u_{T-2}}  sum_{k=0}^{T-1} (x_k - mu_{t+k})' Q_{t+k} (x_k - mu_{t+k}) + sum_k u_k' R u_k
                        + slack penalties
    s.t.  x_0 = x,  x_{k+1} = A x_k + B u_k                                   (eq. 46)
          u_min <= u_k <= u_max,  x_min <= x_k <= x_max (k >= 1),
          lower <= G x_k + H u_k <= upper  (LinearConstraint),

applies ``u_0`` and keeps the plan. Without active constraints this is exactly the LQT
problem on ``reference[t:t+T]`` (batch solution eq. 50), so the MPC plan equals
``lqt(system, reference[t:t+T], R, x)``. Past the end of the reference the last step's
target and precision are repeated.

Problem, workspace, result: an :class:`MPC` is built once per horizon shape (the QP's
structure in CasADi, :class:`~occtrl.control.mpc_qp.MPCQP`; the solver set up on it; the
preallocated data of :class:`~occtrl.control.mpc_data.QPData`, updated in numpy from the
lifted matrices of eq. 48 where only the window moves); :meth:`MPC.solve` returns an
immutable :class:`~occtrl.control.mpc_result.MPCResult`. As a controller (``u = ctrl(t, x)``
like every controller of occtrl) it is wrapped with its reference by
:class:`~occtrl.control.controller.MPCController`. Two forms of the QP:

- ``condensed=True``: the states are eliminated through eq. (48), ``w = [u, slacks]``;
  Hessian ``2 (S_u' Q_s S_u + R_s)`` (eq. 49). Small dense QP: best for active-set solvers
  (DAQP) and dense ProxQP.
- ``condensed=False``: states stay variables with the dynamics as equality rows,
  ``w = [u, x_1..x_{T-1}, slacks]``; the Hessian is block-diagonal with the precisions as
  its entries. Sparse QP: best for OSQP; HPIPM gets the same QP permuted into stage order.

Example::

    mpc = oc.control.MPC(sys, horizon=50, R=1e-3, u_min=-1, u_max=1, solver="daqp")
    res = mpc.solve(t, x, ref)          # res.u (m,), res.plan_x (50, n), res.status, res.solve_time
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

from .._validation import as_array, check_count
from ..exceptions import InputError, SolverError
from ..qp import QPProblem, QPResult, QPSolver, make_solver, solver_class
from ..reference import Reference
from .linear_constraint import LinearConstraint, soft_weights
from .lqt import control_weights
from .mpc_data import QPData
from .mpc_qp import MPCQP
from .mpc_result import MPCResult
from .system import Integrator, LinearSystem


def bounds(value: Any, size: int, name: str, side: int) -> np.ndarray:
    """A bound vector (size,) from None, a scalar or (size,); ``side`` -1 (lower) or +1 (upper).

    Raises:
        InputError: on a wrong shape, NaN, or an infinite bound on the wrong side
            (``u_min = +inf`` or ``u_max = -inf`` admit nothing), naming the entry.
    """
    if value is None:
        return np.full(size, side * np.inf)
    arr = as_array(value, name)
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise InputError(f"{name}: expected a scalar or shape ({size},), got {arr.shape}")
    bad = np.flatnonzero(np.isnan(arr) | (arr == -side * np.inf))
    if bad.size:
        i = bad[0]
        what = "NaN" if np.isnan(arr[i]) else f"{arr[i]} (no value satisfies it)"
        raise InputError(f"{name}: entry {i} is {what}")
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
            solved (infeasible, iteration limit; the error's ``result`` holds the
            :class:`MPCResult`), or ``"previous"`` to return the next command of the last
            good plan with the failed status.
        solver_options: settings passed to the solver (its own names).

    Raises:
        InputError: bad sizes, weights or bounds (NaN, ``u_min > u_max``, ``u_min = +inf``).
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
        horizon = check_count(horizon, "MPC: horizon (steps)", minimum=2, maximum=10**5)
        if on_failure not in ("raise", "previous"):
            raise InputError(f"on_failure must be 'raise' or 'previous', got {on_failure!r}")
        self.system, self.horizon = system, horizon
        self.R = control_weights(R, system.m, self.horizon)  # (m, m) or per window step (T-1, m, m)
        self.u_min, self.u_max, self.x_min, self.x_max = _box(system, u_min, u_max, x_min, x_max)
        self.soft = soft_weights(soft, "soft")
        self.constraints = _all_constraints(system, self.x_min, self.x_max, self.soft, constraints)
        cls = solver_class(solver)  # raises UnknownNameError with close names
        self.condensed = bool(cls.dense) if condensed is None else bool(condensed)
        self.solver, self.warm_start, self.on_failure = solver, bool(warm_start), on_failure
        A, B = np.asarray(system.A), np.asarray(system.B)
        self._qp = qp = MPCQP(A, B, self.horizon, self.R, self.u_min, self.u_max, self.constraints, self.condensed)
        extra = {} if qp.structure is None else {"structure": qp.structure}
        problem = QPProblem(qp.P_pattern, np.zeros(qp.nw), C=qp.C, l=qp.lc0, u=qp.uc0, lb=qp.lw, ub=qp.uw)  # values set per solve
        # no implicit warm start: the MPC passes its shifted plan (or nothing: a cold start)
        self._backend: QPSolver = make_solver(solver, problem, warm_start=False, options=solver_options, **extra)
        # workspace: the QP data (updated in place), row bounds, warm start and last good plan
        self._dense = bool(cls.dense)
        self._data = QPData(qp, system, dense=self._dense)
        self._lc, self._uc = np.empty(qp.nc), np.empty(qp.nc)
        self._scale = np.tile(qp.u_scale, qp.N)
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Forget the previous plan (no warm start on the next solve)."""
        self._last: QPResult | None = None
        self._plan: tuple[np.ndarray, np.ndarray] | None = None
        self._data.reset()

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
        """The symbolic definition ``p = [x0, mu_window, Q_window] -> (P, q, offset)`` of the QP."""
        return self._qp.function

    def qp_matrices(self, t: int, x: np.ndarray, reference: Reference, definition: bool = False) -> dict[str, np.ndarray]:
        """The QP of step ``t`` as dense arrays ``P, q, C, lc, uc, lw, uw`` (for checks).

        Args:
            definition: False for the numbers the solver gets (numpy update), True for the
                evaluation of the symbolic definition (:attr:`casadi_function`).

        The command variables are scaled, ``v = u_scale * u`` (key ``u_scale``, (m,)).
        """
        x = self._check_step(t, x, reference)
        qp = self._qp
        if definition:
            idx = np.minimum(np.arange(t, t + qp.T), reference.T - 1)
            P, q, off = qp.evaluate(x, reference.mu[idx], reference.Q[idx])
        else:
            data = QPData(qp, self.system, dense=True)  # fresh: does not disturb the workspace
            data.update(x, reference, t)
            P, q, off = data.P.copy(), data.q.copy(), data.offset.copy()
        return dict(P=P, q=q, C=qp.C.toarray(), lc=qp.lc0 - off, uc=qp.uc0 - off, lw=qp.lw.copy(), uw=qp.uw.copy(), u_scale=qp.u_scale.copy())

    # ------------------------------------------------------------------ solve
    def _check_step(self, t: int, x: np.ndarray, reference: Reference) -> np.ndarray:
        n = self.system.n
        if isinstance(t, bool) or not isinstance(t, (int, np.integer)) or t < 0:
            raise InputError(f"t must be a non-negative step index (int), got {type(t).__name__} {t!r}; the call is solve(t, x, reference)")
        if not isinstance(reference, Reference):
            raise InputError(f"reference: expected a Reference, got {type(reference).__name__}")
        if reference.n != n:
            raise InputError(f"reference has {reference.n} dimensions but the system state has {n}; use reference.embed({n}, dims) to place it in the state")
        x = as_array(x, "x")
        if x.shape != (n,):
            raise InputError(f"x: expected shape ({n},), got {x.shape}")
        if not np.isfinite(x).all():
            raise InputError(f"x: non-finite state {x}")
        return x

    def solve(self, t: int, x: np.ndarray, reference: Reference) -> MPCResult:
        """Plan from state ``x`` at reference step ``t``.

        Args:
            t: index of the current step in the reference (int >= 0).
            x: measured state (n,).
            reference: Reference with n = system.n dimensions (any length; the last step is
                repeated past its end). Consecutive steps of one reference update the QP
                incrementally.

        Returns:
            An :class:`MPCResult` (``result.u`` is the command to apply).

        Raises:
            SolverError: when the QP is not solved and ``on_failure="raise"`` (its
                ``result`` attribute holds the failed :class:`MPCResult`).
        """
        t0 = time.perf_counter()
        x = self._check_step(t, x, reference)
        qp, data = self._qp, self._data
        data.update(x, reference, int(t))
        np.subtract(qp.lc0, data.offset, out=self._lc)
        np.subtract(qp.uc0, data.offset, out=self._uc)
        w0 = z_box0 = z0 = None
        if self.warm_start and self._last is not None:
            w0, z_box0, z0 = self._last.x[qp.shift_w], self._last.z_box[qp.shift_w], self._last.z[qp.shift_c]
        t1 = time.perf_counter()
        if self._dense:
            self._backend.update(P=data.P, q=data.q, l=self._lc, u=self._uc)
        else:
            self._backend.update(Px=data.Px, q=data.q, l=self._lc, u=self._uc)
        res = self._backend.solve(w0, None, z0, z_box0)
        qp_time = time.perf_counter() - t1
        if not res.usable:
            return self._failed(int(t), res, t0, qp_time)
        self._last = res
        plan_x, plan_u, moved = self._plan_from(x, res.x)
        self._plan = (plan_x, plan_u)
        viol, slack = self._violation(res.x, moved)
        return MPCResult(plan_u[0], plan_x, plan_u, res.status, res.raw_status, res.iterations,
                         time.perf_counter() - t0, qp_time, viol, slack, int(t))  # fmt: skip

    def _plan_from(self, x: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """Commands clipped onto the bounds (a move within the solver tolerance, so hard
        actuator limits hold exactly), the predicted states, and the size of the move."""
        qp = self._qp
        u = w[: qp.nu].reshape(qp.N, qp.m) / qp.u_scale
        plan_u = np.minimum(np.maximum(u, self.u_min), self.u_max)
        moved = float(np.abs(plan_u - u).max())
        if qp.x_slice is None:  # eq. (48): x = S^x x0 + S^u u
            return self._data.states(self._scale * plan_u.ravel()), plan_u, moved
        return np.vstack([x[None], w[qp.x_slice].reshape(qp.N, qp.n)]), plan_u, moved

    def _violation(self, w: np.ndarray, moved: float) -> tuple[float, float]:
        """Largest hard-constraint violation (rows, ``s >= 0``, and the command bounds, in
        command units: the clipping move) and the largest slack."""
        qp = self._qp
        viol = moved
        if qp.nc:
            cw = qp.C @ w
            viol = max(viol, float((cw - self._uc).max()), float((self._lc - cw).max()))
        slack = 0.0
        for s in qp.slacks:
            sv = w[s.index]
            viol, slack = max(viol, -float(sv.min())), max(slack, float(sv.max()))
        return max(viol, 0.0), slack

    def _failed(self, t: int, res: QPResult, t0: float, qp_time: float) -> MPCResult:
        """The failure result: the next command of the last good plan (shifted), or zero."""
        plan_x = plan_u = None
        u = np.zeros(self.system.m)
        if self._plan is not None:
            px, pu = self._plan
            plan_x, plan_u = np.vstack([px[1:], px[-1:]]), np.vstack([pu[1:], pu[-1:]])
            self._plan = (plan_x, plan_u)
            u = plan_u[0].copy()
        u = np.clip(u, self.u_min, self.u_max)
        result = MPCResult(u, plan_x, plan_u, res.status, res.raw_status, res.iterations, time.perf_counter() - t0, qp_time, t=t)
        if self.on_failure == "raise":
            err = SolverError(f"MPC step t={t}: QP {res.status} (solver {self.solver}: {res.raw_status}); "
                              "soften the state constraints (soft=...) to keep running")  # fmt: skip
            err.result = result
            raise err
        return result

    def __repr__(self) -> str:
        form = "condensed" if self.condensed else "sparse"
        return (
            f"MPC(n={self.system.n}, m={self.system.m}, horizon={self.horizon}, solver={self.solver!r}, {form}, "
            f"variables={self.n_variables}, rows={self.n_rows}, constraints={[c.name for c in self.constraints]})"
        )


def _box(system: LinearSystem, u_min, u_max, x_min, x_max) -> tuple[np.ndarray, ...]:
    """Validated command and state bounds (see :func:`bounds`); ``lower > upper`` is rejected."""
    n, m = system.n, system.m
    out = []
    for lo, hi, size, label, what in ((u_min, u_max, m, "u", "command"), (x_min, x_max, n, "x", "state")):
        lo, hi = bounds(lo, size, f"{label}_min", -1), bounds(hi, size, f"{label}_max", +1)
        bad = np.flatnonzero(lo > hi)
        if bad.size:
            raise InputError(f"{label}_min > {label}_max at {what} {bad[0]} ({lo[bad[0]]} > {hi[bad[0]]}): the bounds are infeasible")
        out += [lo, hi]
    return tuple(out)


def _all_constraints(system: LinearSystem, x_min: np.ndarray, x_max: np.ndarray, soft, constraints) -> list[LinearConstraint]:
    """The state box (finite entries only) as a constraint, then the user's rows, checked."""
    n, m = system.n, system.m
    cons = []
    keep = np.isfinite(x_min) | np.isfinite(x_max)
    if keep.any():
        cons.append(LinearConstraint.state_box(n, np.flatnonzero(keep).tolist(), x_min[keep], x_max[keep], soft=soft, name="x bounds"))
    for c in constraints:
        if not isinstance(c, LinearConstraint):
            raise InputError(f"constraints: expected LinearConstraint, got {type(c).__name__}")
        c.check(n, m)
        cons.append(c)
    return cons
