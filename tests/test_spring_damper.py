"""Exact spring-damper rollout: filter = step-by-step recursion = adaptive ODE solution."""

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from occtrl.models.spring_damper import _expm, discretize, rollout

KP, KV = 156.25, 25.0


def test_small_expm_matches_scipy():
    for h in (1e-5, 1e-3, 0.1, 2.0):
        M = np.zeros((4, 4))
        M[:2, :2] = np.array([[0, 1], [-KP, -KV]]) * h
        M[1, 2] = h
        M[2, 3] = 1.0
        np.testing.assert_allclose(_expm(M), expm(M), rtol=1e-12, atol=1e-14)


def test_filter_equals_recursion():
    rng = np.random.default_rng(0)
    T, C, h = 500, 3, 1e-3
    u = rng.standard_normal((T, C)).cumsum(0)
    x0, v0 = rng.standard_normal(C), rng.standard_normal(C)
    x, v = rollout(KP, KV, h, u, x0, v0)
    Ad, B0, B1 = discretize(KP, KV, h)
    s = np.stack([x0, v0])
    for k in range(T - 1):
        s = Ad @ s + np.outer(B0, u[k]) + np.outer(B1, u[k + 1])
    np.testing.assert_allclose(x[-1], s[0], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(v[-1], s[1], rtol=1e-9, atol=1e-9)


def test_exact_for_piecewise_linear_input():
    # first-order hold is exact for an input linear between samples: compare with DOP853
    T, h = 200, 0.01
    tk = np.arange(T) * h
    uk = 100 * np.sin(5 * tk) + 50
    x, v = rollout(KP, KV, h, uk[:, None], np.array([0.3]), np.array([-1.0]))
    sol = solve_ivp(lambda t, y: [y[1], -KP * y[0] - KV * y[1] + np.interp(t, tk, uk)], (0, tk[-1]), [0.3, -1.0],
                    t_eval=tk, rtol=1e-12, atol=1e-12, method="DOP853", max_step=h / 4)
    np.testing.assert_allclose(x[:, 0], sol.y[0], atol=1e-8)
    np.testing.assert_allclose(v[:, 0], sol.y[1], atol=1e-7)


def test_stable_for_large_steps():
    x, _ = rollout(KP, KV, 0.5, np.full((100, 1), KP * 2.0), np.array([0.0]), np.array([0.0]))
    assert np.isfinite(x).all()
    np.testing.assert_allclose(x[-1], 2.0, atol=1e-9)  # settles on kp g / kp
