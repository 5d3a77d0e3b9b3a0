"""MPC: checked against a dense KKT solve of eq. (50), bounded least squares (scipy), SLSQP."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize

import occtrl as oc
from occtrl.control import MPC, Integrator, LinearConstraint
from occtrl.exceptions import InputError, SolverError, UnknownNameError

SOLVERS = [("osqp", False), ("osqp", True), ("daqp", True), ("daqp", False), ("proxqp", True), ("conic:qpoases", True), ("hpipm", False)]


def lifted(A, B, T):
    """S^x (T n, n) and S^u (T n, (T-1) m) of eq. (48), built by plain powers."""
    n, m = B.shape
    Sx = np.vstack([np.linalg.matrix_power(A, k) for k in range(T)])
    Su = np.zeros((T * n, (T - 1) * m))
    for t in range(1, T):
        for k in range(t):
            Su[t * n : (t + 1) * n, k * m : (k + 1) * m] = np.linalg.matrix_power(A, t - 1 - k) @ B
    return Sx, Su


def window(ref, t, T):
    idx = np.minimum(np.arange(t, t + T), ref.T - 1)
    return ref.mu[idx], ref.Q[idx]


def dense_problem(sys_, ref, t, T, R, x0):
    """Least-squares form of eq. (49): || W (Sx x0 + Su u - mu) ||^2 + || R^1/2 u ||^2."""
    A, B = np.asarray(sys_.A), np.asarray(sys_.B)
    n, m = B.shape
    Sx, Su = lifted(A, B, T)
    mu, Q = window(ref, t, T)
    Q = Q.copy()
    Q[0] = 0.0  # x_0 is fixed: its cost is a constant
    Qs = np.zeros((T * n, T * n))
    for k in range(T):
        Qs[k * n : (k + 1) * n, k * n : (k + 1) * n] = Q[k]
    Rs = np.kron(np.eye(T - 1), R * np.eye(m))
    return Sx, Su, Qs, Rs, mu.ravel()


def kkt_solution(sys_, ref, t, T, R, x0):
    """Unconstrained optimum, eq. (50), by a dense solve."""
    Sx, Su, Qs, Rs, mu = dense_problem(sys_, ref, t, T, R, x0)
    u = np.linalg.solve(Su.T @ Qs @ Su + Rs, Su.T @ Qs @ (mu - Sx @ x0))
    return u.reshape(T - 1, -1), (Sx @ x0 + Su @ u).reshape(T, -1)


def random_reference(T, n, seed, scale=1.0):
    rng = np.random.default_rng(seed)
    mu = scale * rng.standard_normal((T, n))
    L = rng.standard_normal((T, n, n))
    Q = L @ np.swapaxes(L, 1, 2) + 0.1 * np.eye(n)
    return oc.Reference(mu, Q)


@pytest.fixture(scope="module")
def system():
    return Integrator(dim=2, order=2, dt=0.1)


@pytest.mark.parametrize("solver,condensed", SOLVERS)
def test_unconstrained_equals_dense_kkt(system, solver, condensed):
    T = 12
    ref = random_reference(30, 4, seed=1, scale=0.1)
    R = 1e-2
    mpc = MPC(system, T, R, solver=solver, condensed=condensed)
    x0 = np.array([0.05, -0.02, 0.1, 0.0])
    for t in (0, 7, 25):  # 25: the window runs past the reference end (padded)
        res = mpc.solve(t, x0, ref)
        u_ref, x_ref = kkt_solution(system, ref, t, T, R, x0)
        scale = max(1.0, np.abs(u_ref).max())
        assert res.status == "solved" and res.ok and res.t == t
        np.testing.assert_allclose(res.plan_u, u_ref, atol=1e-6 * scale)
        np.testing.assert_allclose(res.plan_x, x_ref, atol=1e-6 * scale)
        np.testing.assert_allclose(res.u, u_ref[0], atol=1e-6 * scale)


@pytest.mark.parametrize("solver,condensed", [("osqp", False), ("daqp", True)])
def test_unconstrained_equals_lqt(system, solver, condensed):
    """Without active constraints the MPC plan is the LQT solution over the same window."""
    T = 20
    ref = random_reference(60, 4, seed=5, scale=0.2)
    R = np.array([[2e-2, 5e-3], [5e-3, 1e-2]])
    mpc = MPC(system, T, R, u_min=-50, u_max=50, solver=solver, condensed=condensed)  # inactive bounds
    x = np.array([0.1, -0.1, 0.0, 0.2])
    for t in (0, 13, 40):
        res = mpc.solve(t, x, ref)
        sol = oc.control.lqt(system, ref[t : t + T], R, x, method="recursive")
        scale = max(1.0, np.abs(sol.u).max())
        assert np.abs(sol.u).max() < 50  # the bounds really are inactive
        np.testing.assert_allclose(res.plan_u, sol.u, atol=1e-6 * scale)
        np.testing.assert_allclose(res.plan_x, sol.x, atol=1e-6 * scale)
        x = res.plan_x[1]


def test_condensed_hessian_matches_lifted_product(system):
    """The backward recursion gives 2 (S_u' Q_s S_u + R_s) (eq. 49) and the gradient."""
    T, R = 9, 0.3
    ref = random_reference(T, 4, seed=2)
    mpc = MPC(system, T, R, solver="daqp", condensed=True)
    x0 = np.array([1.0, 2.0, -1.0, 0.5])
    Sx, Su, Qs, Rs, mu = dense_problem(system, ref, 0, T, R, x0)
    for definition in (False, True):  # the numpy update and the symbolic definition
        qp = mpc.qp_matrices(0, x0, ref, definition=definition)
        D = np.diag(1.0 / np.tile(qp["u_scale"], T - 1))  # the QP's variables are v = u_scale * u
        P = D @ (2 * (Su.T @ Qs @ Su + Rs)) @ D
        np.testing.assert_allclose(qp["P"], P, rtol=1e-12, atol=1e-12 * np.abs(P).max())
        np.testing.assert_allclose(qp["q"], D @ (2 * Su.T @ Qs @ (Sx @ x0 - mu)), rtol=1e-10, atol=1e-12)


def bvls_solution(system, ref, t, T, R, x0, lo, hi):
    """Box-constrained optimum by scipy's bounded-variable least squares (a second solver)."""
    Sx, Su, Qs, Rs, mu = dense_problem(system, ref, t, T, R, x0)
    W = _psd_sqrt(Qs)
    M = np.vstack([W.T @ Su, np.sqrt(R) * np.eye(Su.shape[1])])
    b = np.concatenate([W.T @ (mu - Sx @ x0), np.zeros(Su.shape[1])])
    m = system.m
    res = scipy.optimize.lsq_linear(M, b, bounds=(np.tile(lo, T - 1), np.tile(hi, T - 1)), method="bvls", tol=1e-14)
    return res.x.reshape(T - 1, m)


def _psd_sqrt(Q):
    """W with W W' = Q for a positive semi-definite Q (eigen-decomposition)."""
    w, V = np.linalg.eigh(Q)
    return V * np.sqrt(np.maximum(w, 0.0))


@pytest.mark.parametrize("solver,condensed", SOLVERS)
def test_box_constraints_match_bvls(system, solver, condensed):
    T = 15
    ref = random_reference(40, 4, seed=3, scale=1.0)
    R = 1e-2
    lo, hi = np.array([-1.0, -0.5]), np.array([1.0, 0.8])
    mpc = MPC(system, T, R, u_min=lo, u_max=hi, solver=solver, condensed=condensed)
    x0 = np.array([0.5, -0.5, 0.0, 0.3])
    res = mpc.solve(3, x0, ref)
    u_ref = bvls_solution(system, ref, 3, T, R, x0, lo, hi)
    active = (np.abs(u_ref - lo) < 1e-9) | (np.abs(u_ref - hi) < 1e-9)
    assert 0.1 < active.mean() < 0.9  # the test means something: some bounds active, not all
    np.testing.assert_allclose(res.plan_u, u_ref, atol=1e-5)
    tol = 1e-6
    assert (res.plan_u >= lo - tol).all() and (res.plan_u <= hi + tol).all()
    assert (res.u >= lo - tol).all() and (res.u <= hi + tol).all()
    assert res.violation <= tol


def test_general_constraints_match_slsqp(system):
    """Velocity limit via a LinearConstraint, and an acceleration-rate-free workspace half-plane."""
    T, R = 10, 1e-2
    ref = oc.Reference(np.tile([1.0, 0.5, 0.0, 0.0], (T, 1)), np.diag([1.0, 1.0, 0.01, 0.01]))
    x0 = np.array([0.0, 0.0, 0.2, -0.1])
    vel = LinearConstraint.state_box(4, [2, 3], -0.4, 0.4, name="velocity")
    plane = LinearConstraint(G=np.array([[1.0, 1.0, 0.0, 0.0]]), upper=0.15, name="workspace")
    mixed = LinearConstraint(G=np.array([[0.0, 0.0, 1.0, 0.0]]), H=np.array([[0.1, 0.0]]), upper=0.35, lower=-0.35, name="next velocity")
    results = []
    for solver, condensed in (("osqp", False), ("daqp", True), ("proxqp", True), ("hpipm", False)):
        mpc = MPC(system, T, R, u_min=-2, u_max=2, constraints=[vel, plane, mixed], solver=solver, condensed=condensed)
        res = mpc.solve(0, x0, ref)
        assert res.status == "solved"
        results.append(res.plan_u)
    Sx, Su, Qs, Rs, mu = dense_problem(system, ref, 0, T, R, x0)
    Hm = Su.T @ Qs @ Su + Rs
    g = Su.T @ Qs @ (Sx @ x0 - mu)
    n, m = 4, 2
    rows, ub = [], []
    for k in range(1, T):  # state rows on x_1..x_{T-1}
        Sk, ck = Su[k * n : (k + 1) * n], Sx[k * n : (k + 1) * n] @ x0
        for G, lo, hi in ((vel.G, vel.lower, vel.upper), (plane.G, plane.lower, plane.upper)):
            for i in range(G.shape[0]):
                if np.isfinite(hi[i]):
                    rows.append(G[i] @ Sk), ub.append(hi[i] - G[i] @ ck)
                if np.isfinite(lo[i]):
                    rows.append(-G[i] @ Sk), ub.append(-lo[i] + G[i] @ ck)
    for k in range(T - 1):  # mixed rows on (x_k, u_k)
        Sk, ck = Su[k * n : (k + 1) * n], Sx[k * n : (k + 1) * n] @ x0
        Ek = np.zeros((m, Su.shape[1]))
        Ek[:, k * m : (k + 1) * m] = np.eye(m)
        r = mixed.G[0] @ Sk + mixed.H[0] @ Ek
        c = mixed.G[0] @ ck
        rows.append(r), ub.append(mixed.upper[0] - c)
        rows.append(-r), ub.append(-mixed.lower[0] + c)
    Aineq, bineq = np.array(rows), np.array(ub)
    res = scipy.optimize.minimize(
        lambda u: u @ Hm @ u + 2 * g @ u,
        np.zeros(Su.shape[1]),
        jac=lambda u: 2 * Hm @ u + 2 * g,
        bounds=[(-2, 2)] * Su.shape[1],
        constraints=[{"type": "ineq", "fun": lambda u: bineq - Aineq @ u, "jac": lambda u: -Aineq}],
        method="SLSQP",
        options={"ftol": 1e-15, "maxiter": 1000},
    )
    assert res.success
    assert (bineq - Aineq @ res.x).min() > -1e-8
    assert ((bineq - Aineq @ res.x) < 1e-7).sum() >= 2  # some general rows are active
    for plan in results:
        np.testing.assert_allclose(plan.ravel(), res.x, atol=1e-5)


def test_infeasible_hard_reports_status_and_soft_keeps_running(system):
    """Velocity 1.0 with |v| <= 0.2 and |u| <= 1: one step of dt = 0.1 cannot get there."""
    T = 10
    ref = oc.Reference(np.zeros((T, 4)), np.eye(4))
    x0 = np.array([0.0, 0.0, 1.0, 0.0])
    hard = MPC(system, T, 1e-2, u_min=-1, u_max=1, x_min=[-np.inf, -np.inf, -0.2, -0.2], x_max=[np.inf, np.inf, 0.2, 0.2], solver="daqp")
    with pytest.raises(SolverError, match="infeasible") as err:
        hard.solve(0, x0, ref)
    assert err.value.result.status == "infeasible" and not err.value.result.ok
    kept = MPC(system, T, 1e-2, u_min=-1, u_max=1, x_min=[-np.inf, -np.inf, -0.2, -0.2], x_max=[np.inf, np.inf, 0.2, 0.2], solver="daqp", on_failure="previous")
    res = kept.solve(0, x0, ref)
    assert res.status == "infeasible" and np.all(np.abs(res.u) <= 1) and res.plan_u is None
    for solver in ("daqp", "osqp", "proxqp"):
        soft = MPC(system, T, 1e-2, u_min=-1, u_max=1, x_min=[-np.inf, -np.inf, -0.2, -0.2], x_max=[np.inf, np.inf, 0.2, 0.2], soft=(1e3, 1e3), solver=solver)
        x = x0.copy()
        for t in range(15):
            res = soft.solve(t, x, ref)
            assert res.status == "solved"
            x = system.A @ x + system.B @ res.u
        assert res.slack < 1e-6  # once back within the limit the slack is zero (exact penalty)
        np.testing.assert_allclose(np.abs(x[2:]).max() <= 0.2 + 1e-6, True)
    first = MPC(system, T, 1e-2, u_min=-1, u_max=1, x_min=[-np.inf, -np.inf, -0.2, -0.2], x_max=[np.inf, np.inf, 0.2, 0.2], soft=1e3, solver="daqp")
    res = first.solve(0, x0, ref)
    assert res.slack > 0.1  # the violated limit is relaxed, not silently kept
    np.testing.assert_allclose(res.plan_u[0], [-1.0, 0.0], atol=1e-6)  # full braking


@pytest.mark.parametrize("condensed", [True, False])
def test_proxqp_on_an_infeasible_qp_stops_and_says_so(system, condensed):
    """Issue 15 item 8: ProxQP ran 12.8 M iterations (minutes) on this infeasible QP and then
    reported max_iter. Bounded by the QP layer, the MPC reports the failure (infeasible, or
    the iteration bound), raises by default and falls back to zero without a plan."""
    T = 10
    ref = oc.Reference(np.zeros((T, 4)), np.eye(4))
    x0 = np.array([5.0, 0.0, 3.0, 0.0])  # 3 m/s with |v| <= 0.2 and |u| <= 1: no way to comply
    box = dict(u_min=-1, u_max=1, x_min=[-np.inf, -np.inf, -0.2, -0.2], x_max=[np.inf, np.inf, 0.2, 0.2], solver="proxqp", condensed=condensed)
    with pytest.raises(SolverError, match="infeasible|max_iter") as err:
        MPC(system, T, 1e-2, **box).solve(0, x0, ref)
    res = err.value.result
    assert not res.ok and res.status in ("infeasible", "max_iter")
    assert 0 < res.iterations <= 1000 * 200  # outer x inner bound of the layer's ProxQP (12.8 M before)
    kept = MPC(system, T, 1e-2, on_failure="previous", **box).solve(0, x0, ref)
    assert kept.status == res.status and kept.plan_u is None
    np.testing.assert_array_equal(kept.u, 0.0)
    daqp = MPC(system, T, 1e-2, **{**box, "solver": "daqp"}, on_failure="previous").solve(0, x0, ref)
    assert daqp.status == "infeasible"  # a second solver agrees it is infeasible


@pytest.mark.parametrize("solver,factor", [("osqp", 0.9), ("daqp", 0.8)])
def test_warm_start_reduces_iterations(system, solver, factor):
    """Shifted previous plan as the start: fewer ADMM (OSQP) or active-set (DAQP) iterations."""
    T = 30
    ts = np.linspace(0, 2 * np.pi, 120)
    mu = np.zeros((120, 4))
    mu[:, 0], mu[:, 1] = np.cos(ts), np.sin(ts)
    ref = oc.Reference(mu, np.diag([1.0, 1.0, 0.0, 0.0]))
    totals = {}
    for warm in (True, False):
        mpc = MPC(system, T, 1e-2, u_min=-0.6, u_max=0.6, solver=solver, warm_start=warm)
        x = np.zeros(4)
        its = 0
        for t in range(40):
            res = mpc.solve(t, x, ref)
            its += res.iterations
            x = system.A @ x + system.B @ res.u
        totals[warm] = (its, x)
    assert totals[True][0] < factor * totals[False][0]
    np.testing.assert_allclose(totals[True][1], totals[False][1], atol=1e-4)


def test_integrator_limits_hold_in_the_plan():
    """Velocity (state) and acceleration (command) limits of a 3-D double integrator."""
    sys_ = Integrator(dim=3, order=2, dt=0.05)
    lim = oc.control.integrator_limits(sys_, velocity=[0.3, 0.2, 0.1], acceleration=1.0)
    np.testing.assert_array_equal(lim["x_max"], [np.inf] * 3 + [0.3, 0.2, 0.1])
    np.testing.assert_array_equal(lim["u_min"], [-1.0] * 3)
    ref = oc.Reference(np.tile([1.0, -1.0, 0.5, 0, 0, 0], (30, 1)), np.diag([1.0, 1, 1, 0, 0, 0]))
    mpc = MPC(sys_, 30, 1e-3, solver="daqp", **lim)
    res = mpc.solve(0, np.zeros(6), ref)
    v = res.plan_x[:, 3:]
    assert (np.abs(v) <= np.array([0.3, 0.2, 0.1]) + 1e-7).all()
    assert np.isclose(np.abs(v).max(axis=0), [0.3, 0.2, 0.1], atol=1e-6).all()  # all reached
    assert np.abs(res.plan_u).max() <= 1.0 + 1e-9
    with pytest.raises(InputError, match="jerk"):
        oc.control.integrator_limits(sys_, jerk=1.0)


def test_bad_input(system):
    ref = oc.Reference(np.zeros((10, 4)), np.eye(4))
    with pytest.raises(InputError, match="positive definite"):
        MPC(system, 10, np.diag([1.0, -1.0]))
    with pytest.raises(InputError, match="u_min > u_max"):
        MPC(system, 10, 1.0, u_min=1, u_max=-1)
    # bounds that admit no command: rejected, not solved into an infinite command (issue 15 item 9)
    for kw, msg in ((dict(u_min=np.inf), r"u_min: entry 0 is inf"), (dict(u_max=[1.0, -np.inf]), r"u_max: entry 1 is -inf"),
                    (dict(u_min=[0.0, np.nan]), "u_min: entry 1 is NaN"), (dict(x_max=-np.inf), "x_max: entry 0"),
                    (dict(x_min=[0.0, 0.0, np.inf, 0.0]), "x_min: entry 2")):  # fmt: skip
        with pytest.raises(InputError, match=msg):
            MPC(system, 10, 1.0, **kw)
    with pytest.raises(InputError, match="no value satisfies"):
        LinearConstraint(G=np.eye(4), lower=np.inf)
    with pytest.raises(UnknownNameError, match="osqp"):
        MPC(system, 10, 1.0, solver="osq")
    with pytest.raises(InputError, match="horizon"):
        MPC(system, 1, 1.0)
    with pytest.raises(InputError, match="sparse form"):
        MPC(system, 10, 1.0, solver="hpipm", condensed=True)
    with pytest.raises(InputError, match="sparse form"):
        MPC(system, 10, 1.0, x_max=[1.0, 1.0, 1.0, 1.0], soft=1.0, solver="hpipm")
    mpc = MPC(system, 10, 1.0)
    with pytest.raises(InputError, match="embed"):
        mpc.solve(0, np.zeros(4), oc.Reference(np.zeros((10, 2)), np.eye(2)))
    with pytest.raises(InputError, match="non-finite"):
        mpc.solve(0, np.array([0.0, np.nan, 0.0, 0.0]), ref)
    with pytest.raises(InputError, match="shape"):
        mpc.solve(0, np.zeros(3), ref)
    with pytest.raises(InputError, match="step index"):
        mpc.solve(np.zeros(4), ref, 0)  # the old argument order (x, ref, t)
    with pytest.raises(InputError, match="step index"):
        mpc.solve(-1, np.zeros(4), ref)
    with pytest.raises(InputError, match="columns"):
        MPC(system, 10, 1.0, constraints=[LinearConstraint(G=np.eye(3), upper=1.0)])


def test_does_not_modify_inputs(system):
    x = np.array([0.1, 0.2, 0.3, 0.4])
    x_copy = x.copy()
    mu = np.ones((10, 4))
    ref = oc.Reference(mu, np.eye(4))
    mpc = MPC(system, 8, 1e-2, u_min=-0.1, u_max=0.1)
    res = mpc.solve(0, x, ref)
    np.testing.assert_array_equal(x, x_copy)
    with pytest.raises(ValueError):
        res.plan_u[0, 0] = 1.0  # a result is immutable
    with pytest.raises(AttributeError):
        res.status = "solved"
    np.testing.assert_array_equal(mu, np.ones((10, 4)))


def test_public_call_from_design(system):
    """The call written in DESIGN.md works as written."""
    sys_ = oc.control.Integrator(dim=2, order=2, dt=0.01)
    ref = oc.Reference.via_points(100, {50: ([0.5, 0.2, 0, 0], np.diag([1, 1, 0, 0])), -1: ([1.0, 0.0, 0, 0], np.eye(4))})
    mpc = oc.control.MPC(sys_, horizon=50, R=1e-3, u_min=-1, u_max=1)
    res = mpc.solve(0, np.zeros(4), ref)
    assert res.u.shape == (2,) and res.plan_x.shape == (50, 4) and res.plan_u.shape == (49, 2)
    assert np.abs(res.u).max() <= 1 + 1e-6
    ctrl = oc.control.MPCController(mpc, ref)  # the controller convention: u = ctrl(t, x)
    np.testing.assert_allclose(ctrl(0, np.zeros(4)), res.u, atol=1e-9)
    assert ctrl.last.status == "solved"


def test_horizon_and_state_are_named_errors():
    # issue 15 (catalogue): horizon=None/inf reached int(), 10**9 a casadi bad_alloc; a string
    # or ragged state a raw float() error
    system = Integrator(2, order=2, dt=0.05)
    for horizon in (None, "abc", float("inf"), 10**9, 2.5):
        with pytest.raises(InputError, match="horizon"):
            MPC(system, horizon, 1e-2)
    mpc = MPC(system, 10, 1e-2, solver="osqp")
    ref = oc.Reference(np.zeros((20, 4)), np.broadcast_to(np.eye(4), (20, 4, 4)))
    for x in ("abc", [[1.0, 2.0], [3.0]], {"a": 1}):
        with pytest.raises(InputError, match="x"):
            mpc.solve(0, x, ref)
