"""BalanceMPC: the LQR of the LIPM (scipy's DARE) when no row is active, a batch QP solved by
scipy's SLSQP and other QP backends when the CoP bounds are, the CoP in the polygon, the
capture constraint feasible exactly when the capture point is inside, a closed loop on the
LIPM bounded by the capturability of a push."""

import math

import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import minimize

from occtrl.control import LIPM, BalanceMPC, SupportPolygon
from occtrl.exceptions import InputError

MODEL = LIPM(0.877)


def feet() -> SupportPolygon:
    """Talos's two sole rectangles at half-sitting (MuJoCo plant, measured)."""
    centers = np.array([[-0.0142, 0.0866, 0.0], [-0.0142, -0.0834, 0.0]])
    return SupportPolygon.from_rectangles(centers, np.stack([np.eye(3)] * 2), np.array([[0.1056, 0.0621]] * 2))


def lifted(A, B, N):
    """x_k = Sx[k] x0 + Su[k] p (k = 0..N), built by numpy products (independent of CasADi)."""
    n, m = B.shape
    Sx, Su = np.zeros((N + 1, n, n)), np.zeros((N + 1, n, m * N))
    Sx[0] = np.eye(n)
    for k in range(N):
        Sx[k + 1] = A @ Sx[k]
        Su[k + 1] = A @ Su[k]
        Su[k + 1][:, m * k : m * k + m] = B
    return Sx, Su


def test_unconstrained_plan_is_the_lqr_of_the_lipm():
    far = SupportPolygon(np.array([[-50.0, -50.0], [50.0, -50.0], [50.0, 50.0], [-50.0, 50.0]]))
    target = np.array([0.01, -0.02])
    mpc = BalanceMPC(MODEL, far, horizon=1.0, dt=0.02, com_weight=30.0, velocity_weight=3.0, cop_weight=0.5, target=target)
    P = scipy.linalg.solve_discrete_are(mpc.A, mpc.B, mpc.Q, mpc.R)
    np.testing.assert_allclose(mpc.P, P, rtol=1e-10)
    K = np.linalg.solve(mpc.R + mpc.B.T @ P @ mpc.B, mpc.B.T @ P @ mpc.A)
    rng = np.random.default_rng(0)
    for _ in range(5):
        x = rng.normal(scale=[0.05, 0.05, 0.3, 0.3])
        plan = mpc.solve(0.0, x)
        assert plan.ok and plan.capturable
        e = x - np.r_[target, 0.0, 0.0]
        for k in range(mpc.N):  # the whole plan is the LQR's closed loop: cost-to-go P at every stage
            np.testing.assert_allclose(plan.cop[k] - target, -K @ e, atol=1e-9)
            np.testing.assert_allclose(plan.states[k], e + np.r_[target, 0.0, 0.0], atol=1e-9)
            e = (mpc.A - mpc.B @ K) @ e


def test_qp_numbers_are_the_symbolic_definition():
    mpc = BalanceMPC(MODEL, feet(), horizon=0.6, dt=0.03)
    rng = np.random.default_rng(1)
    x, p = rng.normal(scale=[0.02, 0.02, 0.2, 0.2]), rng.normal(scale=0.05, size=2 * mpc.N)
    poly = mpc.polygon
    f = mpc.function(x=x, c_target=mpc.target, H=poly.normals, h=poly.offsets, u=p)
    f0 = mpc.function(x=x, c_target=mpc.target, H=poly.normals, h=poly.offsets, u=np.zeros_like(p))
    d = mpc.qp_data(x)
    assert float(f["cost"] - f0["cost"]) == pytest.approx(0.5 * p @ d["P"] @ p + d["q"] @ p, rel=1e-12)
    np.testing.assert_allclose(np.array(f["upper"]).ravel() - np.array(f["rows"]).ravel(), d["u"] - d["C"] @ p, atol=1e-12)
    np.testing.assert_allclose(np.array(f["lower"]).ravel() - np.array(f["rows"]).ravel(), d["l"] - d["C"] @ p, atol=1e-12)
    Sx, Su = lifted(mpc.A, mpc.B, mpc.N)
    np.testing.assert_allclose(np.array(f["states"]), Sx @ x + Su @ p, atol=1e-12)


def batch_qp_slsqp(mpc, x):
    """The MPC's problem written again from its definition (numpy lifted matrices) and solved
    by scipy's SLSQP."""
    N, cs = mpc.N, mpc.target
    Sx, Su = lifted(mpc.A, mpc.B, N)
    xr = np.r_[cs, 0.0, 0.0]

    def cost(p):
        X = Sx @ x + Su @ p
        E = X - xr
        U = p.reshape(N, 2) - cs
        return (np.einsum("ki,ij,kj->", E[:N], mpc.Q, E[:N]) + np.einsum("ki,ij,kj->", U, mpc.R, U) + E[N] @ mpc.P @ E[N])

    H, h = mpc.polygon.normals, mpc.polygon.offsets - mpc.margin
    xi_row = np.hstack([np.eye(2), np.eye(2) / mpc.model.omega])

    def rows(p):  # >= 0 inside
        X = Sx[N] @ x + Su[N] @ p
        return np.r_[(h[None] - p.reshape(N, 2) @ H.T).ravel(), h - H @ (xi_row @ X)]

    res = minimize(cost, np.tile(cs, N), method="SLSQP", constraints=[{"type": "ineq", "fun": rows}], options={"ftol": 1e-15, "maxiter": 500})
    assert res.success, res.message
    return res.x.reshape(N, 2)


@pytest.mark.parametrize("x", [[0.0, 0.0, 0.22, 0.05], [0.02, -0.03, -0.25, 0.3], [-0.01, 0.01, 0.1, -0.4]])
def test_active_cop_bounds_match_slsqp_and_other_backends(x):
    x = np.array(x)
    kw = dict(horizon=0.5, dt=0.025, com_weight=100.0, velocity_weight=10.0, cop_weight=1.0, target=[-0.003, 0.0015])
    mpc = BalanceMPC(MODEL, feet(), **kw)
    plan = mpc.solve(0.0, x)
    assert plan.ok
    inner = mpc.polygon.shrunk(mpc.margin)
    assert np.any(np.abs(inner.distance(plan.cop)) < 1e-9)  # some CoP rows are active
    np.testing.assert_allclose(plan.cop, batch_qp_slsqp(mpc, x), atol=2e-6)
    for solver in ("proxqp", "qpoases", "osqp"):
        other = BalanceMPC(MODEL, feet(), solver=solver, **kw).solve(0.0, x)
        assert other.ok, other.status
        np.testing.assert_allclose(other.cop, plan.cop, atol=1e-6)


def test_capture_constraint_is_feasible_exactly_when_the_capture_point_is_inside():
    mpc = BalanceMPC(MODEL, feet(), horizon=1.6, dt=0.02, target=[-0.003, 0.0015])
    inner = mpc.polygon.shrunk(mpc.margin)
    rng = np.random.default_rng(2)
    seen = {True: 0, False: 0}
    for _ in range(150):
        x = np.r_[rng.normal(scale=0.03, size=2), rng.normal(scale=0.35, size=2)]
        xi = MODEL.capture_point(x)
        if abs(inner.distance(xi)) < 1e-5:
            continue
        plan = mpc.solve(0.0, x)
        inside = bool(inner.contains(xi))
        assert plan.capturable == inside, (x, xi, plan.status)
        assert plan.fallback == ("" if inside else "relaxed")
        assert np.all(inner.distance(plan.cop) <= 1e-8)  # the CoP plan stays in the polygon, fallback included
        assert np.isfinite(plan.states).all()
        np.testing.assert_allclose(plan.capture_point, xi)
        seen[inside] += 1
    assert min(seen.values()) > 20


def test_iteration_bound_and_failures_never_stop_the_loop():
    mpc = BalanceMPC(MODEL, feet(), max_iter=1)
    inner = mpc.polygon.shrunk(mpc.margin)
    statuses = set()
    for x in ([0.0, 0.0, 0.25, 0.1], [0.0, 0.0, 0.6, 0.0], [0.0, 0.0, 0.1, -0.2]):
        plan = mpc.solve(0.0, np.array(x))
        statuses.add(plan.status)
        assert plan.fallback in ("relaxed", "projection") or plan.ok
        assert np.isfinite(plan.cop).all() and np.all(inner.distance(plan.cop) <= 1e-8)
    assert "max_iter" in statuses


def test_reference_follows_the_plan():
    mpc = BalanceMPC(MODEL, feet(), dt=0.02)
    plan = mpc.solve(1.5, np.array([0.0, 0.0, 0.2, 0.0]))
    for k in (0, 1, 7, mpc.N - 1):
        c, cd, cdd = plan.reference(1.5 + k * mpc.dt)
        np.testing.assert_allclose(np.r_[c, cd], plan.states[k], atol=1e-12)
        np.testing.assert_allclose(cdd, MODEL.acceleration(plan.states[k, :2], plan.cop[k]), atol=1e-12)
    eps = 1e-6  # velocity is the derivative of position inside an interval
    c1, cd1, _ = plan.reference(1.5 + 0.013)
    c2, _, _ = plan.reference(1.5 + 0.013 + eps)
    np.testing.assert_allclose((c2 - c1) / eps, cd1, atol=1e-5)
    with pytest.raises(ValueError):
        plan.cop[0, 0] = 1.0


def push_bound(model, d, T):
    """Largest push velocity J/m (m/s) of duration T from rest that a CoP ``d`` ahead of the
    CoM, applied from the push's start, can capture: xi(T) = p_max gives
    J/m = w^2 d T e^{wT} / (e^{wT} - 1)."""
    w = model.omega
    return w * w * d * T * math.exp(w * T) / math.expm1(w * T)


def lipm_push_trial(mpc, dv, T=0.1, duration=3.0, dt=1e-3, replan=10):
    """The LIPM at 1 kHz with the MPC's CoP replanned every ``replan`` steps and a push of
    ``dv`` m/s (impulse / mass) along +x over ``T`` s from t = 0.2 s. Returns (fell,
    final state, any infeasible step)."""
    x = np.r_[mpc.target, 0.0, 0.0]
    poly, w2 = mpc.polygon, mpc.model.omega**2
    infeasible, p = False, mpc.target
    mpc.reset()
    for k in range(int(duration / dt)):
        t = k * dt
        if k % replan == 0:
            plan = mpc.solve(t, x)
            infeasible |= not plan.capturable
        p = plan.reference(t)[0] - plan.reference(t)[2] / w2  # the plan's CoP at t
        f = dv / T if 0.2 <= t < 0.2 + T - 1e-12 else 0.0
        c, cd, _ = mpc.model.flow(x, p - np.array([f / w2, 0.0]), dt)  # c'' = w^2 (c - p) + f
        x = np.r_[c, cd]
        if not poly.contains(mpc.model.capture_point(x), margin=-0.05):
            return True, x, infeasible
    return False, x, infeasible


def test_lipm_closed_loop_recovers_below_the_capture_bound_and_not_above():
    mpc = BalanceMPC(MODEL, feet(), horizon=1.6, dt=0.02, target=[-0.003, 0.0015])
    front = mpc.polygon.vertices[:, 0].max()
    d = front - mpc.target[0]
    ideal = push_bound(MODEL, d, 0.1)  # no controller on a LIPM with this polygon does better
    fell, x, infeasible = lipm_push_trial(mpc, 0.9 * push_bound(MODEL, d - mpc.margin, 0.1))
    assert not fell and not infeasible
    np.testing.assert_allclose(x, np.r_[mpc.target, 0, 0], atol=2e-3)
    fell, x, infeasible = lipm_push_trial(mpc, 1.03 * ideal)
    assert fell and infeasible


def test_bad_input_is_named():
    with pytest.raises(InputError, match="horizon"):
        BalanceMPC(MODEL, feet(), horizon=0.001)
    with pytest.raises(KeyError, match="daqp"):
        BalanceMPC(MODEL, feet(), solver="daq")
    with pytest.raises(InputError, match="leaves no polygon"):
        BalanceMPC(MODEL, feet(), margin=0.5)
    with pytest.raises(InputError, match="cop_weight"):
        BalanceMPC(MODEL, feet(), cop_weight=-1.0)
    with pytest.raises(InputError, match="state x"):
        BalanceMPC(MODEL, feet()).solve(0.0, np.array([0.0, np.nan, 0.0, 0.0]))


def test_horizon_is_a_checked_number_of_seconds():
    # issue 15 (catalogue): horizon=None/"abc" gave "must be real number", 1e300 s a casadi error
    lipm = LIPM(0.8)
    poly = SupportPolygon(np.array([[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]]))
    for horizon in (None, "abc", 1e300, 0.001, 1 + 1j):
        with pytest.raises(InputError, match="horizon"):
            BalanceMPC(lipm, poly, horizon=horizon, dt=0.05)
