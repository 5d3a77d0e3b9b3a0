"""Strict cascade: against an exact lexicographic reference and SLSQP with inequalities."""

import numpy as np
import pytest
from ik_support import lexicographic_reference
from scipy.optimize import minimize

from occtrl.ik import LevelRows, make_backend, solve_strict


def _levels(rng, n, sizes):
    out = []
    for me, mi in sizes:
        out.append(LevelRows(rng.standard_normal((me, n)), rng.standard_normal(me),
                             rng.standard_normal((mi, n)), rng.standard_normal(mi) + 1.0))
    return out


@pytest.mark.parametrize("backend", ["daqp", "proxsuite", "osqp"])
def test_equality_hierarchy_matches_exact_reference(backend):
    rng = np.random.default_rng(10)
    n = 10
    levels = _levels(rng, n, [(4, 0), (8, 0), (5, 0)])  # level 1 infeasible in part: 4 + 8 > 10
    inf = np.full(n, np.inf)
    dq, res, relaxed, ok = solve_strict(levels, -inf, inf, [make_backend(backend) for _ in levels], 1e-12, np.eye(n))
    ref = lexicographic_reference([lv.A for lv in levels], [lv.b for lv in levels], n)
    assert ok and not any(relaxed)
    ref_res = [lv.residual(ref) for lv in levels]
    tol = 1e-5 if backend == "osqp" else 1e-7  # OSQP's ADMM tolerance is 1e-6
    np.testing.assert_allclose(res[:2], ref_res[:2], atol=10 * tol)
    assert res[0] < tol


def _slsqp_level(levels, k, prev, n, lb, ub):
    """Level k by SLSQP: min ||A_k x - b_k||^2 + ||max(G_k x - h_k, 0)||^2 keeping the higher
    levels' achieved values (independent reference)."""
    cons = []
    for i in range(k):
        lv, x_i = levels[i], prev[i]
        if lv.n_eq:
            cons.append({"type": "eq", "fun": lambda x, lv=lv, t=lv.A @ x_i: lv.A @ x - t})
        if lv.n_in:
            slack = np.maximum(lv.G @ x_i, lv.h)
            cons.append({"type": "ineq", "fun": lambda x, lv=lv, t=slack: t - lv.G @ x})
    lv = levels[k]

    def f(x):
        r = lv.A @ x - lv.b
        v = np.maximum(lv.G @ x - lv.h, 0)
        return r @ r + v @ v

    x0 = prev[k - 1] if k else np.zeros(n)
    sol = minimize(f, x0, constraints=cons, bounds=list(zip(lb, ub)), method="SLSQP",
                   options={"ftol": 1e-14, "maxiter": 500})
    return sol.x, sol.fun


def test_inequalities_and_bounds_against_slsqp():
    rng = np.random.default_rng(11)
    n = 6
    levels = _levels(rng, n, [(0, 3), (2, 2), (3, 0)])
    levels[1].h -= 3.0  # level 1's inequalities infeasible with level 0: relaxed
    lb, ub = -0.5 * np.ones(n), 0.5 * np.ones(n)
    dq, res, relaxed, ok = solve_strict(levels, lb, ub, [make_backend("daqp") for _ in levels], 1e-12, np.eye(n))
    assert ok
    prev = []
    for k in range(3):
        x, fun = _slsqp_level(levels, k, prev, n, lb, ub)
        prev.append(x)
        assert res[k] ** 2 <= fun + 1e-6  # the cascade is at least as good as SLSQP, level by level
        assert res[k] ** 2 >= fun - 1e-5
    assert np.all(dq >= lb - 1e-12) and np.all(dq <= ub + 1e-12)
    assert relaxed[1]


def test_closed_form_and_pinned_routes_match_the_cascade():
    from occtrl.ik.strict import solve_strict_unconstrained

    rng = np.random.default_rng(12)
    n = 10
    levels = _levels(rng, n, [(3, 2), (3, 0), (6, 0)])
    for lv in levels:
        lv.b *= 0.01  # small steps: no bound active
        lv.h = np.abs(lv.h) + 1.0  # inequalities inactive
    lb, ub = -np.ones(n), np.ones(n)
    cascade, res, _, ok = solve_strict(levels, lb, ub, [make_backend("daqp") for _ in levels], 1e-9, np.eye(n))
    fast = solve_strict_unconstrained(levels, lb, ub, 1e-9, np.eye(n))
    assert ok and fast is not None
    np.testing.assert_allclose(fast[0], cascade, atol=1e-8)
    pinned, res_p, _, ok_p = solve_strict(levels, lb, ub, [make_backend("daqp") for _ in levels], 1e-9, np.eye(n),
                                          pinned=(make_backend("daqp"), []))
    assert ok_p
    np.testing.assert_allclose(res_p[:2], 0.0, atol=1e-9)  # feasible higher levels: residual 0
    np.testing.assert_allclose(pinned, cascade, atol=1e-6)  # = cascade up to its damping
    # an active bound: the closed form declines
    assert solve_strict_unconstrained(levels, -1e-4 * np.ones(n), 1e-4 * np.ones(n), 1e-9, np.eye(n)) is None
