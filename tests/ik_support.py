"""Helpers shared by the IK tests: random configurations and finite-difference Jacobians."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from occtrl.ik import RobotState


def random_configuration(robot, rng: np.random.Generator, shrink: float = 0.9) -> np.ndarray:
    """Random q: free-flyer pose near the origin, joints uniform inside (shrunk) limits."""
    q = np.array(robot.q0, dtype=float)
    start = 0
    if robot.floating_base:
        q[:3] = rng.uniform(-0.5, 0.5, 3)
        quat = rng.standard_normal(4)
        q[3:7] = quat / np.linalg.norm(quat)
        start = 7
    lo, hi = robot.lower[start:], robot.upper[start:]
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo) * shrink
    q[start:] = mid + half * rng.uniform(-1, 1, lo.shape)
    return q


def fd_jacobian(task, robot, q: np.ndarray, h: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """(analytic J, central finite differences of compute_error) at q, both (dim, nv)."""
    st = RobotState(robot)
    st.update(q)
    task.prepare(st)
    J = np.array(task.compute_jacobian(st))
    e0 = np.array(task.compute_error(st))
    Jfd = np.zeros((e0.shape[0], robot.nv))
    for i in range(robot.nv):
        d = np.zeros(robot.nv)
        d[i] = h
        st.update(pin.integrate(robot.model, q, d))
        ep = np.array(task.compute_error(st))
        st.update(pin.integrate(robot.model, q, -d))
        em = np.array(task.compute_error(st))
        Jfd[:, i] = (ep - em) / (2 * h)
    return J, Jfd


def lexicographic_reference(As, bs, n):
    """Exact lexicographic least squares without bounds (nested nullspace bases, SVD),
    minimum-norm at the end: the reference for equality-only hierarchies."""
    import scipy.linalg as sl

    x = np.zeros(n)
    Z = np.eye(n)
    for A, b in zip(As, bs):
        if Z.shape[1] == 0:
            break
        M = A @ Z
        z = np.linalg.lstsq(M, b - A @ x, rcond=1e-12)[0]
        x = x + Z @ z
        N = sl.null_space(M, rcond=1e-12)
        Z = Z @ N
    return x


def level_cost(lv, x):
    """1/2 ||A x - b||^2 + 1/2 ||max(G x - h, 0)||^2: what a level minimises."""
    r = lv.A @ x - lv.b
    v = np.maximum(lv.G @ x - lv.h, 0.0)
    return 0.5 * (r @ r + v @ v)


def lexicographic_gaps(levels, hard, x, tol=1e-12, starts=3, seed=0, feasible_tol=1e-12):
    """Independent check that ``x`` is a lexicographic optimum, on the FINAL solution only.

    For each level i, SLSQP (scipy, another algorithm) minimises level i's cost over the hard
    constraints and ``cost_j(x') <= cost_j(x) (1 + tol)`` for every higher level j, from x and
    random starts. Returns, per level, ``cost_i(x) - best`` (> 0: some point keeps every
    higher level as good and does better at level i: x is not lexicographically optimal).
    A lower level that breaks a higher one shows at that higher level.
    """
    from scipy.optimize import minimize

    rng = np.random.default_rng(seed)
    n = x.shape[0]
    bounds = [(a if np.isfinite(a) else None, b if np.isfinite(b) else None) for a, b in zip(hard.lb, hard.ub)]
    cons = []
    if hard.n_eq:
        cons.append({"type": "eq", "fun": lambda y: hard.A @ y - hard.b, "jac": lambda y: hard.A})
    up, lo = np.isfinite(hard.u), np.isfinite(hard.l)  # all rows in one vector constraint each (fast)
    if up.any():
        Cu, u = hard.C[up], hard.u[up]
        cons.append({"type": "ineq", "fun": lambda y, Cu=Cu, u=u: u - Cu @ y, "jac": lambda y, Cu=Cu: -Cu})
    if lo.any():
        Cl, l = hard.C[lo], hard.l[lo]
        cons.append({"type": "ineq", "fun": lambda y, Cl=Cl, l=l: Cl @ y - l, "jac": lambda y, Cl=Cl: Cl})
    gaps = []
    for lv in levels:
        def grad(y, lv=lv):
            return lv.A.T @ (lv.A @ y - lv.b) + lv.G.T @ np.maximum(lv.G @ y - lv.h, 0.0)

        best = level_cost(lv, x)
        for s in range(starts):
            y0 = x if s == 0 else x + 0.1 * rng.standard_normal(n)
            if bounds:
                y0 = np.clip(y0, hard.lb, hard.ub)
            sol = minimize(lambda y, lv=lv: level_cost(lv, y), y0, jac=grad, bounds=bounds, constraints=cons,
                           method="SLSQP", options={"ftol": 1e-15, "maxiter": 1000})
            y = sol.x
            feasible = hard.violation(y) < 1e-8 and all(np.min(np.atleast_1d(c["fun"](y)), initial=0) > -1e-8 for c in cons if c["type"] == "ineq")
            if feasible and level_cost(lv, y) < best:
                best = level_cost(lv, y)
        gaps.append(level_cost(lv, x) - best)
        cj = level_cost(lv, x)
        if cj <= feasible_tol:  # a satisfied level: its rows exactly (a cost bound would leave sqrt(tol) to exploit)
            if lv.n_eq:
                cons = cons + [{"type": "eq", "fun": lambda y, lv=lv: lv.A @ y - lv.b, "jac": lambda y, lv=lv: lv.A}]
            if lv.n_in:
                cons = cons + [{"type": "ineq", "fun": lambda y, lv=lv: lv.h - lv.G @ y, "jac": lambda y, lv=lv: -lv.G}]
        else:
            cons = cons + [{"type": "ineq", "fun": lambda y, lv=lv, cj=cj + tol * (1 + cj): cj - level_cost(lv, y),
                            "jac": lambda y, lv=lv: -(lv.A.T @ (lv.A @ y - lv.b) + lv.G.T @ np.maximum(lv.G @ y - lv.h, 0.0))[None]}]
    return np.array(gaps)


def fd_drift(task, robot, q: np.ndarray, v: np.ndarray, h: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """(analytic J'v, central differences of J(q(t)) v along q(t) = q (+) t v) at q, v.

    Along q(t) = integrate(q, t v) the tangent velocity is constant (a = 0), so
    d/dt (J(q(t)) v) at t = 0 is the drift J'v."""
    st = RobotState(robot)
    st.update(q, v)
    task.prepare(st)
    drift = np.array(task.compute_drift(st))
    jv = []
    for s in (h, -h):
        st.update(pin.integrate(robot.model, q, s * v))
        jv.append(np.array(task.compute_jacobian(st)) @ v)
    return drift, (jv[0] - jv[1]) / (2 * h)
