import numpy as np
import pytest
from scipy.integrate import solve_ivp

from occtrl.exceptions import InputError
from occtrl.refine import ViapointTask


def test_shapes_and_zero_weights_baseline():
    t = ViapointTask(1)
    assert t.T == 76 and t.i_via == 30 and t.n_params == 10
    y, ydd = t.rollout(np.zeros(10))
    assert y.shape == (1, 76, 1)
    # no forcing: the delayed-goal spring-damper converges to the attractor 4.0
    assert abs(y[0, -1, 0] - 4.0) < 1e-3
    np.testing.assert_allclose(t.step_costs(np.zeros((3, 10))).sum(1), t.cost(np.zeros((3, 10))))


def test_rollout_is_affine_and_matches_finite_difference_acceleration():
    t = ViapointTask(2)
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(2, 20)) * 50
    ya, _ = t.rollout(a)
    yb, _ = t.rollout(b)
    ym, _ = t.rollout(0.5 * (a + b))
    np.testing.assert_allclose(ym, 0.5 * (ya + yb), atol=1e-10)
    y, ydd = t.rollout(a)
    # Euler: y[t+1] - 2 y[t] + y[t-1] = dt^2 ydd[t-1]
    np.testing.assert_allclose(np.diff(y[0], 2, axis=0), t.dt**2 * ydd[0, :-2], atol=1e-9)


def _closed_form_optimum(t):
    """J* of the 1-D task without a solver: the acceleration cost is a quadratic
    q(θ) = wq |A θ + b|^2; minimizing it with the via-point value y_v = a θ + b0 held gives
    q*(y_v) = q0 + c (y_v - v0)^2, c = wq / (a G^-1 a^T), G = A^T A, v0 the via-point value of
    the unconstrained minimizer; the hinge max(0, |y_v - 3| - r) then moves y_v from v0
    towards the tube by 1 / (2c), stopping at its border."""
    P = t.n_params
    E = np.vstack([np.zeros(P), np.eye(P)])
    y, ydd = t.rollout(E)
    A = (ydd[1:] - ydd[0]).reshape(P, -1).T
    b = ydd[0].ravel()
    a = y[1:, t.i_via, 0] - y[0, t.i_via, 0]
    b0 = y[0, t.i_via, 0]
    wq = t.acceleration_weight / t.T
    G = A.T @ A
    th0 = -np.linalg.solve(G, A.T @ b)
    q0 = wq * float((A @ th0 + b) @ (A @ th0 + b))
    v0 = float(a @ th0 + b0)
    c = wq / float(a @ np.linalg.solve(G, a))
    lo, hi = 3.0 - t.viapoint_radius, 3.0 + t.viapoint_radius
    if v0 < lo:
        v = min(v0 + 1 / (2 * c), lo)
        return q0 + c * (v - v0) ** 2 + (lo - v)
    if v0 > hi:
        v = max(v0 - 1 / (2 * c), hi)
        return q0 + c * (v - v0) ** 2 + (v - hi)
    return q0


@pytest.mark.parametrize(("gating", "jstar"), [("current", 0.026732), ("2018", 0.026262)])
def test_exact_optimum_is_a_minimum(gating, jstar):
    # issue 15 item 18c: dmpbbo's current task (for_gating(tau, 0.1)) has J* = 0.026732,
    # the earlier one (SigmoidSystem(tau, 1, -15, 0.85)) 0.026262
    t = ViapointTask(1, gating=gating)
    theta, J = t.optimum()
    assert J == pytest.approx(_closed_form_optimum(t), abs=1e-9)
    assert J == pytest.approx(jstar, abs=5e-7)
    rng = np.random.default_rng(1)
    around = theta + rng.normal(size=(200, 10)) * 1.0
    assert t.cost(around).min() >= J - 1e-9


def test_gating_is_dmpbbos_sigmoid_system():
    # dmpbbo integrates xd = r x (1 - x / K) from x(0) = 1; for_gating(tau, 0.1) puts the gate at
    # 0.1 at t = tau; the 2018 version is 0.2455 there
    cur, old = ViapointTask(1), ViapointTask(1, gating="2018")
    assert cur.gating[0] == pytest.approx(1.0) and old.gating[0] == pytest.approx(1.0)
    assert cur._gating(np.array([cur.tau]))[0] == pytest.approx(0.1, abs=1e-10)
    assert old._gating(np.array([old.tau]))[0] == pytest.approx(0.24550254, abs=1e-8)
    D = 1e-6
    r = -np.log(((1 + D) / 0.1 - 1) / D) / cur.tau
    sol = solve_ivp(lambda _, x: r * x * (1 - x / (1 + D)), (0, cur.ts[-1]), [1.0], t_eval=cur.ts, rtol=1e-12, atol=1e-14)
    # the start sits 1e-6 below the capacity K: the ODE amplifies the solver's local error by
    # ~1e6 before the fall, so only ~1e-6 agreement is meaningful here
    np.testing.assert_allclose(cur.gating, sol.y[0], atol=2e-6)
    with pytest.raises(InputError, match="gating"):
        ViapointTask(1, gating="2023")


def test_sizes_and_weights_are_checked():
    # issue 15 (catalogue): n_basis=None/"abc"/inf reached int(), n_dims=True passed as 1,
    # NaN weights returned a NaN cost
    for kw in (dict(n_basis=None), dict(n_basis="abc"), dict(n_basis=float("inf")), dict(n_basis=10**9), dict(n_dims=True)):
        with pytest.raises(InputError, match="n_basis|n_dims"):
            ViapointTask(**kw)
    task = ViapointTask(1, 5)
    for theta in (np.full(5, np.nan), "abc", [[1.0, 2.0], [3.0]]):
        with pytest.raises(InputError, match="thetas"):
            task(theta)
