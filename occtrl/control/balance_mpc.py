"""Balance MPC: the centre of pressure over a receding horizon, built symbolically in CasADi.

At time ``t`` with the measured CoM state ``x = [c, c']`` the MPC plans the centre of
pressure ``p_0 .. p_{N-1}`` (held over intervals of ``dt``) of the LIPM
(:mod:`occtrl.control.lipm`) by the QP::

    min   sum_{k<N} e_k' Q e_k + (p_k - c*)' R (p_k - c*)  +  e_N' P e_N,     e_k = x_k - [c*, 0]
    s.t.  x_0 = x,  x_{k+1} = A x_k + B p_k                            (exact LIPM steps)
          H p_k <= h - margin                 (CoP in the support polygon, every k)
          H xi_N <= h - margin,  xi_N = c_N + c'_N / omega       (capture constraint)

with ``c*`` the CoM target (its ground projection) and ``P`` the stabilizing solution of the
discrete algebraic Riccati equation of ``(A, B, Q, R)``: without active rows the plan is the
infinite-horizon LQR's, ``p_k - c* = -K e_k`` (DARE terminal cost). Weights are given per
second (``Q = dt diag(w_c, w_c, w_v, w_v)``, ``R = dt w_p I``) so that a change of ``dt``
keeps the continuous cost.

The capture constraint makes infeasibility meaningful: the LIPM's capture point obeys
``xi_{k+1} - p_k = e^{omega dt} (xi_k - p_k)``, so for any edge ``n' y <= h`` with
``n' xi_0 > h`` every admissible CoP gives ``n' xi_{k+1} - h >= e^{omega dt} (n' xi_k - h) > 0``,
while ``p_k = xi_0`` holds ``xi`` still when ``xi_0`` is inside. Hence the QP is feasible iff
the measured capture point is in the (shrunk) polygon: exactly capturability without a step,
for any horizon. An infeasible step is reported (``status = "infeasible"``) and the loop
goes on with the plan of the same QP without the capture constraint (always feasible:
the CoP pressed against the polygon's edge); should no QP answer within its bounds, the
CoP is the capture point projected onto the polygon.

The QP is condensed (the CoP plan is the only variable, ``2N`` of them) and formulated ONCE
in CasADi as a function of the parameters ``(x, c*, H, h)``; every quantity of it is affine
in ``x`` and ``c*``, so the constant maps (Hessian, gradient map, rows and their offsets,
predicted states) are read from the symbolic Jacobians once, and a step is a few
matrix-vector products and one warm-started solve of a persistent :mod:`occtrl.qp` solver
(bounded iterations and time, status checked). The measured CoP is not used: the CoP is the
model's input, not its state; the plan starts from the measured CoM position and velocity
alone.

The model is the LIPM by measurement: on Talos in MuJoCo (``balance_push_talos``, torso
pushes of 0.1 s) a LIPM-plus-flywheel variant of this QP (centroidal angular momentum as a
bounded state, its rate as an input, the flywheel at rest at the end), with the whole-body QP
tracking its CoM and, in a second test, its angular momentum, recovered 17-22.5 N·s where
this LIPM MPC recovers 26-30 N·s with the same whole-body QP (git history: "BalanceMPC
generalized to the LIPM plus flywheel").
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from .._validation import check_count, check_real, finite_vector
from ..exceptions import InputError
from ..qp import QPProblem, QPSolver, make_solver, solver_class
from .balance_plan import BalancePlan
from .lipm import LIPM
from .lqr import solve_dare
from .support_polygon import SupportPolygon


def _positive(value: float, name: str, strict: bool = True) -> float:
    return check_real(value, f"BalanceMPC {name}", strict=strict)


class BalanceMPC:
    """Receding-horizon CoP planning on the LIPM with the support polygon and capturability.

    Problem (constants, built once), workspace (persistent solvers, warm-started between
    calls) and result (:class:`~occtrl.control.balance_plan.BalancePlan`, immutable).
    ``plan = mpc.solve(t, x)``; ``u = mpc(t, x)`` returns the CoP to apply now (2,), the
    command of the LIPM plant.

    Args:
        model: the LIPM (CoM height).
        polygon: the support polygon (world frame).
        horizon: planning horizon, s (>= dt; 1.6 s covers about five time constants
            ``1 / omega`` of Talos).
        dt: interval of the plan, s (the CoP is held over each; the MPC may be called at
            any rate: each call replans from the measured state).
        com_weight, velocity_weight, cop_weight: ``w_c`` (1/(m^2 s)), ``w_v``
            (1/((m/s)^2 s)), ``w_p`` (1/(m^2 s)) of the cost.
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
        margin: float = 0.01,
        target: np.ndarray | None = None,
        solver: str = "daqp",
        max_iter: int = 500,
        time_limit: float = 0.05,
    ) -> None:
        if not isinstance(model, LIPM):
            raise InputError(f"BalanceMPC model: expected an LIPM, got {type(model).__name__}")
        if not isinstance(polygon, SupportPolygon):
            raise InputError(f"BalanceMPC polygon: expected a SupportPolygon, got {type(polygon).__name__}")
        self.dt = _positive(dt, "dt")
        horizon = check_real(horizon, "BalanceMPC horizon", minimum=self.dt, unit="s")
        self.N = check_count(round(horizon / self.dt), "BalanceMPC horizon / dt (steps)", maximum=10**4)
        self.model, self.margin = model, _positive(margin, "margin", strict=False)
        w_c, w_v, w_p = (_positive(w, n) for w, n in ((com_weight, "com_weight"), (velocity_weight, "velocity_weight"), (cop_weight, "cop_weight")))
        solver_class(solver)  # an unknown name raises here, with the close ones
        self.solver, self.max_iter, self.time_limit = solver, int(max_iter), float(time_limit)
        self.A, self.B = model.matrices(self.dt)
        self.Q = self.dt * np.diag([w_c, w_c, w_v, w_v])
        self.R = self.dt * w_p * np.eye(2)
        self.P = solve_dare(self.A, self.B, self.Q, self.R)  # terminal cost: the LQR's cost-to-go
        self._n_edges = -1  # set_polygon formulates the QP for the polygon's number of edges
        self.set_polygon(polygon)
        self.set_target(polygon.centroid if target is None else target)
        self.last: BalancePlan | None = None

    # ------------------------------------------------------------------ formulation
    def _formulate(self) -> ca.Function:
        """The QP as a CasADi function ``(x, c*, H, h, p) -> (cost, rows, row bounds, states)``
        of the CoP plan ``p`` (2N,): the one definition every number below is read from."""
        N, omega = self.N, self.model.omega
        A, B, Q, R, P = (ca.DM(M) for M in (self.A, self.B, self.Q, self.R, self.P))
        x0, cs = ca.SX.sym("x", 4), ca.SX.sym("c_target", 2)
        H, h = ca.SX.sym("H", self._n_edges, 2), ca.SX.sym("h", self._n_edges)
        w = ca.SX.sym("p", 2, N)
        xr = ca.vertcat(cs, ca.SX.zeros(2))
        x, cost, rows, states = x0, 0, [], [x0]
        for k in range(N):
            e, u = x - xr, w[:, k] - cs
            cost += ca.bilin(Q, e, e) + ca.bilin(R, u, u)
            rows.append(ca.mtimes(H, w[:, k]))
            x = ca.mtimes(A, x) + ca.mtimes(B, w[:, k])
            states.append(x)
        e = x - xr
        cost += ca.bilin(P, e, e)
        rows.append(ca.mtimes(H, x[:2] + x[2:] / omega))  # capture point at the end of the horizon
        bounds = ca.repmat(h - self.margin, N + 1, 1)
        return ca.Function("balance_qp", [x0, cs, H, h, ca.vec(w)], [cost, ca.vertcat(*rows), bounds, ca.horzcat(*states).T],
                           ["x", "c_target", "H", "h", "p"], ["cost", "rows", "upper", "states"])  # fmt: skip

    def _constant_maps(self) -> None:
        """Hessian, gradient map and state maps from the symbolic function (H-independent)."""
        f, n = self.function, 2 * self.N
        x0, cs, w = ca.SX.sym("x", 4), ca.SX.sym("c", 2), ca.SX.sym("p", n)
        H, h = ca.SX.sym("H", self._n_edges, 2), ca.SX.sym("h", self._n_edges)
        out = f(x=x0, c_target=cs, H=H, h=h, p=w)
        par = ca.vertcat(x0, cs)
        grad = ca.gradient(out["cost"], w)
        X = ca.vec(out["states"].T)  # (N + 1) * 4, state by state
        maps = ca.Function("maps", [], [ca.hessian(out["cost"], w)[0], ca.jacobian(grad, par), ca.jacobian(X, x0), ca.jacobian(X, w)])()
        self._hess = np.array(maps["o0"])
        self._grad_map = np.array(maps["o1"])  # q = G [x, c*] (the gradient at p = 0)
        self._Sx, self._Sp = np.array(maps["o2"]), np.array(maps["o3"])  # states = Sx x + Sp p
        self._row_function = ca.Function("rows", [H, h], [ca.jacobian(out["rows"], w), ca.jacobian(out["rows"], x0), out["upper"]])

    def set_polygon(self, polygon: SupportPolygon) -> None:
        """A new support polygon (the solvers are set up again when its number of edges changes).

        Raises:
            InputError: when the margin leaves no polygon.
        """
        if not isinstance(polygon, SupportPolygon):
            raise InputError(f"BalanceMPC polygon: expected a SupportPolygon, got {type(polygon).__name__}")
        polygon.shrunk(self.margin)  # raises when the margin leaves nothing
        if polygon.n_edges != self._n_edges:
            self._n_edges = polygon.n_edges
            self.function = self._formulate()
            self._constant_maps()
        self.polygon = polygon
        rows = self._row_function(polygon.normals, polygon.offsets)
        self._C, self._Dx, self._upper0 = np.array(rows[0]), np.array(rows[1]), np.array(rows[2]).ravel()
        self._n_cop_rows = polygon.n_edges * self.N
        self._upper = self._upper0.copy()
        self._q = np.zeros(2 * self.N)
        self._setup_solvers()

    def _setup_solvers(self) -> None:
        kw = dict(max_iter=self.max_iter, time_limit=self.time_limit, warm_start=True)
        r = self._n_cop_rows
        self._qp: QPSolver = make_solver(self.solver, QPProblem(self._hess, self._q, C=self._C, u=self._upper), **kw)
        self._relaxed: QPSolver = make_solver(self.solver, QPProblem(self._hess, self._q, C=self._C[:r], u=self._upper[:r]), **kw)

    def set_target(self, target: np.ndarray) -> None:
        """The CoM target ``c*`` (2,) (ground projection), m."""
        self.target = finite_vector(np.asarray(target, dtype=float)[:2], 2, "BalanceMPC target")

    def reset(self) -> None:
        """Cold-start the next solve (forget the working sets and the last plan)."""
        self._qp.reset()
        self._relaxed.reset()
        self.last = None

    # ------------------------------------------------------------------ step
    def qp_data(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """The QP of state ``x`` as the solver gets it: ``P, q, C, u`` (rows ``C p <= u``)."""
        x = finite_vector(x, 4, "BalanceMPC state x")
        return dict(P=self._hess.copy(), q=self._grad_map @ np.r_[x, self.target], C=self._C.copy(), u=self._upper0 - self._Dx @ x)

    def solve(self, t: float, x: np.ndarray) -> BalancePlan:
        """Plan from the measured state ``x = [c_x, c_y, c'_x, c'_y]`` (4,) at time ``t`` (s).

        Returns:
            the :class:`BalancePlan` (also kept as :attr:`last`); never raises on an
            infeasible or unsolved QP (its status says so).
        """
        t0 = time.perf_counter()
        x = finite_vector(x, 4, "BalanceMPC state x")
        np.matmul(self._grad_map, np.r_[x, self.target], out=self._q)
        np.subtract(self._upper0, self._Dx @ x, out=self._upper)
        self._qp.update(q=self._q, u=self._upper)
        res = self._qp.solve()
        qp_time, iters, status, fallback, p = res.solve_time, res.iterations, res.status, "", None
        if res.usable:
            p = res.x
        else:
            if status != "infeasible":
                self._qp.reset()  # a stopped solve leaves no useful working set
            r = self._n_cop_rows
            self._relaxed.update(q=self._q, u=self._upper[:r])
            rel = self._relaxed.solve()
            qp_time, iters = qp_time + rel.solve_time, iters + rel.iterations
            if rel.usable:
                p, fallback = rel.x, "relaxed"
            else:
                self._relaxed.reset()
                xi = self.model.capture_point(x)
                p, fallback = np.tile(self.polygon.shrunk(self.margin).project(xi), self.N), "projection"
        states = (self._Sx @ x + self._Sp @ p).reshape(self.N + 1, 4)
        plan = BalancePlan(float(t), x, p.reshape(self.N, 2).copy(), states, self.dt, self.model.capture_point(x), status, fallback,
                           int(iters), qp_time, time.perf_counter() - t0, self.model)  # fmt: skip
        self.last = plan
        return plan

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        """The CoP to apply now (2,), m: ``solve(t, x).cop[0]``."""
        return self.solve(t, x).cop[0].copy()

    def __repr__(self) -> str:
        return (f"BalanceMPC(N={self.N} x {self.dt:g} s, {self.polygon.n_edges} edges, margin={self.margin:g} m, "
                f"{2 * self.N} variables, {self._C.shape[0]} rows, solver={self.solver!r})")  # fmt: skip
