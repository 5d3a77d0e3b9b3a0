"""Balance MPC: the centre of pressure (and the angular momentum) over a receding horizon,
built symbolically in CasADi.

At time ``t`` with the measured centroidal state ``x`` the MPC plans the inputs
``u_0 .. u_{N-1}`` (held over intervals of ``dt``) of a centroidal model: the LIPM
(:mod:`occtrl.control.lipm`, ``x = [c, c']``, ``u = p`` the CoP) or the LIPM plus flywheel
(:mod:`occtrl.control.flywheel_lipm`, ``x = [c, c', lambda, phi]``, ``u = [p, delta]``), by
the QP::

    min   sum_{k<N} e_k' Q e_k + (u_k - u*)' R (u_k - u*)  +  e_N' P e_N,    e_k = x_k - x*
    s.t.  x_0 = x,  x_{k+1} = A x_k + B u_k                         (exact model steps)
          H p_k <= h - margin                 (CoP in the support polygon, every k)
          |lambda_k| <= lambda_max, |phi_k| <= phi_max, |delta_k| <= delta_max   (flywheel)
          H xi_N <= h - margin,  xi_N = c_N + c'_N / omega       (capture constraint)
          lambda_N = 0                                           (flywheel at rest)

with ``x* = [c*, 0 ...]``, ``u* = [c*, 0]`` (``c*`` the CoM target's ground projection) and
``P`` the stabilizing solution of the discrete algebraic Riccati equation of
``(A, B, Q, R)``: without active rows the plan is the infinite-horizon LQR's,
``u_k - u* = -K e_k``. Weights are given per second (``Q = dt diag(w)``) so that a change
of ``dt`` keeps the continuous cost.

The capture constraint makes infeasibility meaningful. For the LIPM the capture point obeys
``xi_{k+1} - p_k = e^{omega dt} (xi_k - p_k)``, so for an edge ``n' y <= h`` with
``n' xi_0 > h`` every admissible CoP gives ``n' xi_{k+1} - h >= e^{omega dt} (n' xi_k - h) > 0``,
while ``p_k = xi_0`` holds ``xi`` still when ``xi_0`` is inside: the QP is feasible iff the
measured capture point is in the (shrunk) polygon, capturability without a step, for any
horizon. The flywheel enlarges that region by at most ``delta_max (1 - e^{-omega T_1})^2``
along an edge normal (bang-bang flywheel of half-period ``T_1``, Pratt et al. 2006). An
infeasible step is reported (``status = "infeasible"``) and the loop goes on with the plan
of the same QP without the terminal rows (the CoP rows and the flywheel's bounds kept:
always feasible for the LIPM, and for the flywheel while the measured momentum and
excursion are within their bounds); should no QP answer within its bounds, the CoP is the capture point projected
onto the polygon, held, the flywheel idle.

The QP is condensed (the inputs are the only variables, ``m N`` of them) and formulated
ONCE in CasADi as a function of the parameters ``(x, c*, H, h)``; all of it is affine in
``x`` and ``c*``, so the constant maps (Hessian, gradient map, rows and their offsets,
predicted states) are read from the symbolic Jacobians once, and a step is a few
matrix-vector products and one warm-started solve of a persistent :mod:`occtrl.qp` solver
(bounded iterations and time, status checked). The measured CoP is not an input of the
MPC: the CoP is the model's input, not its state; the plan starts from the measured CoM
position and velocity (and, with a flywheel, the measured centroidal angular momentum and
its excursion: its integral since the start, or the upper body's measured angle times its
inertia, as the caller measures it).

Measured on Talos in MuJoCo (``balance_push_talos``, torso pushes of 0.1 s, whole-body QP
of :mod:`occtrl.loops`): with the torso held upright at the WBC's top level both the LIPM
MPC and a CoM PD stop upright at the ankle's reach (29.4 and 31.25 N·s); with the centroidal
momentum at the top level instead, the flywheel MPC recovers 33.1 N·s back upright (torso
within 0.3 rad) and stands up to 36.25 N·s, while the CoM PD with the momentum damped to
zero folds at the hips and stays folded from about 15 N·s on (upright up to 14.4 N·s; it
stands, folded, up to 41.25 N·s: its top level relaxed, the hip strategy emerges from the
least-squares compromise between the CoM and momentum rows). The LIPM MPC on that WBC
recovers less (28.75 N·s): its plan, tracked faithfully, asks for no more than the ankle gives.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from .._validation import check_count, check_real, finite_vector
from ..exceptions import InputError
from ..qp import QPProblem, QPSolver, make_solver, solver_class
from .balance_plan import BalancePlan
from .flywheel_lipm import FlywheelLIPM
from .lipm import LIPM
from .lqr import solve_dare
from .support_polygon import SupportPolygon


def _positive(value: float, name: str, strict: bool = True) -> float:
    return check_real(value, f"BalanceMPC {name}", strict=strict)


class BalanceMPC:
    """Receding-horizon centroidal planning with the support polygon and capturability.

    Problem (constants, built once), workspace (persistent solvers, warm-started between
    calls) and result (:class:`~occtrl.control.balance_plan.BalancePlan`, immutable).
    ``plan = mpc.solve(t, x)``; ``u = mpc(t, x)`` returns the input to apply now (m,), the
    command of the model as a plant (the CoP, and the CMP-CoP offset with a flywheel).

    Args:
        model: :class:`~occtrl.control.lipm.LIPM` or
            :class:`~occtrl.control.flywheel_lipm.FlywheelLIPM`.
        polygon: the support polygon (world frame).
        horizon: planning horizon, s (>= dt; 1.6 s is about five time constants
            ``1 / omega`` of Talos).
        dt: interval of the plan, s (the inputs are held over each; the MPC may be called
            at any rate: each call replans from the measured state).
        com_weight, velocity_weight, cop_weight: ``w_c`` (1/(m^2 s)), ``w_v``
            (1/((m/s)^2 s)), ``w_p`` (1/(m^2 s)) of the cost.
        momentum_weight, angle_weight, offset_weight: flywheel weights on ``lambda``
            (1/((m s)^2 s)), ``phi`` (1/((m s^2)^2 s)) and ``delta`` (1/(m^2 s)); ignored by
            the LIPM. A large ``offset_weight`` keeps the flywheel a reserve.
        margin: distance kept from the polygon's edges by the CoP and the final capture
            point, m.
        target: CoM target ``c*`` (2,) in metres (default: the polygon's centroid);
            :meth:`set_target` changes it.
        solver: an :mod:`occtrl.qp` solver name (the condensed QP is dense: active-set
            ``"daqp"`` is the natural one; ``"proxqp"``, ``"qpoases"``, ``"osqp"`` work).
        max_iter: iteration bound of each solve. time_limit: seconds per solve.

    Raises:
        InputError: bad weights, horizon, margin (leaving no polygon) or solver.
    """

    def __init__(
        self,
        model: LIPM,
        polygon: SupportPolygon,
        horizon: float = 1.6,
        dt: float = 0.02,
        com_weight: float = 100.0,
        velocity_weight: float = 10.0,
        cop_weight: float = 1.0,
        momentum_weight: float = 1e3,
        angle_weight: float = 1e3,
        offset_weight: float = 100.0,
        margin: float = 0.01,
        target: np.ndarray | None = None,
        solver: str = "daqp",
        max_iter: int = 500,
        time_limit: float = 0.05,
    ) -> None:
        if not isinstance(model, LIPM):
            raise InputError(f"BalanceMPC model: expected an LIPM or a FlywheelLIPM, got {type(model).__name__}")
        self.dt = _positive(dt, "dt")
        horizon = check_real(horizon, "BalanceMPC horizon", minimum=self.dt, unit="s")
        self.N = check_count(round(horizon / self.dt), "BalanceMPC horizon / dt (steps)", maximum=10**4)
        self.model, self.margin = model, _positive(margin, "margin", strict=False)
        self.flywheel = isinstance(model, FlywheelLIPM)
        names = ("com_weight", "velocity_weight", "cop_weight", "momentum_weight", "angle_weight", "offset_weight")
        w = dict(zip(names, (_positive(v, k) for k, v in zip(names, (com_weight, velocity_weight, cop_weight, momentum_weight, angle_weight, offset_weight)))))
        solver_class(solver)  # an unknown name raises here, with the close ones
        self.solver, self.max_iter, self.time_limit = solver, int(max_iter), float(time_limit)
        self.A, self.B = model.matrices(self.dt)
        q_diag = [w["com_weight"]] * 2 + [w["velocity_weight"]] * 2 + ([w["momentum_weight"]] * 2 + [w["angle_weight"]] * 2) * self.flywheel
        r_diag = [w["cop_weight"]] * 2 + [w["offset_weight"]] * 2 * self.flywheel
        self.Q, self.R = self.dt * np.diag(q_diag), self.dt * np.diag(r_diag)
        self.P = solve_dare(self.A, self.B, self.Q, self.R)  # terminal cost: the LQR's cost-to-go
        self._n_edges = -1  # set_polygon formulates the QP for the polygon's number of edges
        self.set_polygon(polygon)
        self.set_target(polygon.centroid if target is None else target)
        self.last: BalancePlan | None = None

    # ------------------------------------------------------------------ formulation
    def _formulate(self) -> ca.Function:
        """The QP as a CasADi function ``(x, c*, H, h, u) -> (cost, rows, lower, upper, states)``
        of the input plan ``u`` (m N,): the one definition every number below is read from.
        Rows: the CoP rows of every stage, then the flywheel's momentum and excursion bounds
        and the terminal rows (capture point, flywheel at rest): the relaxed QP keeps the CoP
        rows only, so that it is feasible from any state."""
        N, n, m, omega, nh = self.N, self.model.n, self.model.m, self.model.omega, self._n_edges
        A, B, Q, R, P = (ca.DM(M) for M in (self.A, self.B, self.Q, self.R, self.P))
        x0, cs = ca.SX.sym("x", n), ca.SX.sym("c_target", 2)
        H, h = ca.SX.sym("H", nh, 2), ca.SX.sym("h", nh)
        U = ca.SX.sym("u", m, N)
        xr, ur = ca.vertcat(cs, ca.SX.zeros(n - 2)), ca.vertcat(cs, ca.SX.zeros(m - 2))
        x, cost, states = x0, 0, [x0]
        rows, lo, up = [], [], []
        inf = ca.DM.inf(nh)
        fly_rows, fly_lo, fly_up = [], [], []
        for k in range(N):
            e, v = x - xr, U[:, k] - ur
            cost += ca.bilin(Q, e, e) + ca.bilin(R, v, v)
            rows.append(ca.mtimes(H, U[:2, k]))
            lo.append(-inf)
            up.append(h - self.margin)
            x = ca.mtimes(A, x) + ca.mtimes(B, U[:, k])
            states.append(x)
            if self.flywheel:  # |lambda_k|, |phi_k| bounded, k = 1..N
                lam_max, _, phi_max = self.model.limits
                fly_rows.append(x[4:8])
                bound = ca.DM([lam_max] * 2 + [phi_max] * 2)
                fly_lo.append(-bound)
                fly_up.append(bound)
        rows, lo, up = rows + fly_rows, lo + fly_lo, up + fly_up
        e = x - xr
        cost += ca.bilin(P, e, e)
        rows.append(ca.mtimes(H, x[:2] + x[2:4] / omega))  # capture point at the end of the horizon
        lo.append(-inf)
        up.append(h - self.margin)
        if self.flywheel:
            rows.append(x[4:6])  # the flywheel at rest
            lo.append(ca.DM.zeros(2))
            up.append(ca.DM.zeros(2))
        out = [cost, ca.vertcat(*rows), ca.vertcat(*lo), ca.vertcat(*up), ca.horzcat(*states).T]
        return ca.Function("balance_qp", [x0, cs, H, h, ca.vec(U)], out, ["x", "c_target", "H", "h", "u"], ["cost", "rows", "lower", "upper", "states"])

    def _read_maps(self) -> None:
        """Hessian, gradient map, state maps and the polygon-dependent row function, read
        from the symbolic definition."""
        f, nu, n = self.function, self.model.m * self.N, self.model.n
        x0, cs, w = ca.SX.sym("x", n), ca.SX.sym("c", 2), ca.SX.sym("u", nu)
        H, h = ca.SX.sym("H", self._n_edges, 2), ca.SX.sym("h", self._n_edges)
        out = f(x=x0, c_target=cs, H=H, h=h, u=w)
        grad = ca.gradient(out["cost"], w)
        X = ca.vec(out["states"].T)  # (N + 1) n, state by state
        maps = ca.Function("maps", [], [ca.hessian(out["cost"], w)[0], ca.jacobian(grad, ca.vertcat(x0, cs)), ca.jacobian(X, x0), ca.jacobian(X, w)])()
        self._hess = np.array(maps["o0"])
        self._grad_map = np.array(maps["o1"])  # q = G [x, c*] (the gradient at u = 0)
        self._Sx, self._Su = np.array(maps["o2"]), np.array(maps["o3"])  # states = Sx x + Su u
        jac = [ca.jacobian(out["rows"], w), ca.jacobian(out["rows"], x0), out["lower"], out["upper"]]
        self._row_function = ca.Function("rows", [H, h], jac)
        m, N = self.model.m, self.N
        self._lb, self._ub = np.full(m * N, -np.inf), np.full(m * N, np.inf)
        if self.flywheel:  # |delta_k| <= delta_max as simple bounds
            d = self.model.limits[1]
            for j in (2, 3):
                self._lb[j::m], self._ub[j::m] = -d, d

    def set_polygon(self, polygon: SupportPolygon) -> None:
        """A new support polygon (the QP is formulated again when its number of edges changes).

        Raises:
            InputError: not a polygon, or the margin leaves none.
        """
        if not isinstance(polygon, SupportPolygon):
            raise InputError(f"BalanceMPC polygon: expected a SupportPolygon, got {type(polygon).__name__}")
        polygon.shrunk(self.margin)  # raises when the margin leaves nothing
        if polygon.n_edges != self._n_edges:
            self._n_edges = polygon.n_edges
            self.function = self._formulate()
            self._read_maps()
        self.polygon = polygon
        C, Dx, lo, up = (np.array(a) for a in self._row_function(polygon.normals, polygon.offsets))
        self._C, self._Dx, self._l0, self._u0 = C, Dx, lo.ravel(), up.ravel()
        # the relaxed QP's rows: the CoP's and the flywheel's bounds (without these, its plan
        # would spend momentum the upper body cannot hold), not the terminal rows
        self._n_stage_rows = (polygon.n_edges + 4 * self.flywheel) * self.N
        self._l, self._u, self._q = self._l0.copy(), self._u0.copy(), np.zeros(self.model.m * self.N)
        kw = dict(max_iter=self.max_iter, time_limit=self.time_limit, warm_start=True)
        r = self._n_stage_rows
        full = QPProblem(self._hess, self._q, C=C, l=self._l, u=self._u, lb=self._lb, ub=self._ub)
        relaxed = QPProblem(self._hess, self._q, C=C[:r], l=self._l[:r], u=self._u[:r], lb=self._lb, ub=self._ub)
        self._qp: QPSolver = make_solver(self.solver, full, **kw)
        self._relaxed: QPSolver = make_solver(self.solver, relaxed, **kw)

    def set_target(self, target: np.ndarray) -> None:
        """The CoM target ``c*`` (2,) (ground projection), m."""
        self.target = finite_vector(np.asarray(target, dtype=float)[:2], 2, "BalanceMPC target")

    def reset(self) -> None:
        """Cold-start the next solve (forget the working sets and the last plan)."""
        self._qp.reset()
        self._relaxed.reset()
        self.last = None

    # ------------------------------------------------------------------ step
    def _state(self, x: np.ndarray) -> np.ndarray:
        return finite_vector(x, self.model.n, "BalanceMPC state x")

    def qp_data(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """The QP of state ``x`` as the solver gets it: ``P, q, C, l, u, lb, ub``."""
        x = self._state(x)
        off = self._Dx @ x
        return dict(P=self._hess.copy(), q=self._grad_map @ np.r_[x, self.target], C=self._C.copy(), l=self._l0 - off, u=self._u0 - off,
                    lb=self._lb.copy(), ub=self._ub.copy())  # fmt: skip

    def solve(self, t: float, x: np.ndarray) -> BalancePlan:
        """Plan from the measured state ``x`` (n,) at time ``t`` (s).

        Returns:
            the :class:`BalancePlan` (also kept as :attr:`last`); never raises on an
            infeasible or unsolved QP (its status says so).
        """
        t0 = time.perf_counter()
        x = self._state(x)
        np.matmul(self._grad_map, np.r_[x, self.target], out=self._q)
        off = self._Dx @ x
        np.subtract(self._l0, off, out=self._l)
        np.subtract(self._u0, off, out=self._u)
        self._qp.update(q=self._q, l=self._l, u=self._u)
        res = self._qp.solve()
        qp_time, iters, status, fallback = res.solve_time, res.iterations, res.status, ""
        if res.usable:
            u = res.x
        else:
            u, fallback, extra = self._fallback(x, status)
            qp_time, iters = qp_time + extra[0], iters + extra[1]
        m = self.model.m
        states = (self._Sx @ x + self._Su @ u).reshape(self.N + 1, self.model.n)
        plan = BalancePlan(float(t), x, u.reshape(self.N, m).copy(), states, self.dt, self.model.capture_point(x), status, fallback,
                           int(iters), qp_time, time.perf_counter() - t0, self.model)  # fmt: skip
        self.last = plan
        return plan

    def _fallback(self, x: np.ndarray, status: str) -> tuple[np.ndarray, str, tuple[float, int]]:
        """The relaxed QP's plan (no terminal rows) or, failing that, the projected capture point."""
        if status != "infeasible":
            self._qp.reset()  # a stopped solve leaves no useful working set
        r = self._n_stage_rows
        self._relaxed.update(q=self._q, l=self._l[:r], u=self._u[:r])
        rel = self._relaxed.solve()
        if rel.usable:
            return rel.x, "relaxed", (rel.solve_time, rel.iterations)
        self._relaxed.reset()
        p = self.polygon.shrunk(self.margin).project(self.model.capture_point(x))
        u = np.zeros((self.N, self.model.m))
        u[:, :2] = p
        return u.ravel(), "projection", (rel.solve_time, rel.iterations)

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        """The input to apply now (m,): ``solve(t, x).inputs[0]``."""
        return self.solve(t, x).inputs[0].copy()

    def __repr__(self) -> str:
        kind = "LIPM+flywheel" if self.flywheel else "LIPM"
        return (f"BalanceMPC({kind}, N={self.N} x {self.dt:g} s, {self.polygon.n_edges} edges, margin={self.margin:g} m, "
                f"{self.model.m * self.N} variables, {self._C.shape[0]} rows, solver={self.solver!r})")  # fmt: skip
