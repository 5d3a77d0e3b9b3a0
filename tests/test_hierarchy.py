"""Strict hierarchies (occtrl.qp.hierarchy), checked on the FINAL solution against every
higher level: nested-nullspace reference (equalities), SLSQP certificate (inequalities, bounds,
hard rows), and the certificate shown to catch a lower level that breaks a higher one."""

import numpy as np
import pytest
from ik_support import level_cost, lexicographic_gaps, lexicographic_reference

from occtrl.qp import HardConstraints, HierarchyWorkspace, LevelRows, solve_hierarchy, solve_hierarchy_daqp
from occtrl.qp.hierarchy import solve_hierarchy_closed_form


def random_levels(rng, n, sizes, h_shift=1.0):
    return [LevelRows(rng.standard_normal((me, n)), rng.standard_normal(me), rng.standard_normal((mi, n)),
                      rng.standard_normal(mi) + h_shift) for me, mi in sizes]  # fmt: skip


@pytest.mark.parametrize("solver,box", [("daqp", False), ("proxqp", False), ("osqp", False), ("daqp", True)])
@pytest.mark.parametrize("pinned_first", [True, False])
def test_equality_hierarchy_matches_nested_nullspace_reference(solver, box, pinned_first):
    rng = np.random.default_rng(10)
    n = 10
    levels = random_levels(rng, n, [(4, 0), (8, 0), (5, 0)])  # level 1 infeasible in part: 4 + 8 > 10
    ws = HierarchyWorkspace(solver, pinned_first=pinned_first, equality_box=box)
    res = solve_hierarchy(levels, HardConstraints(n), ws, damping=1e-12)
    ref = lexicographic_reference([lv.A for lv in levels], [lv.b for lv in levels], n)
    assert res.ok and res.route == "cascade"  # the pinned route declines: level 1 is infeasible
    tol = 1e-5 if solver == "osqp" else 1e-7  # OSQP's ADMM tolerance is 1e-6
    for lv in levels[:2]:  # the FINAL x, level by level (the last level is free up to damping)
        assert abs(lv.residual(res.x) - lv.residual(ref)) < 10 * tol
    np.testing.assert_allclose(levels[0].A @ res.x, levels[0].b, atol=tol)


def hard_rows(rng, n):
    """Hard equalities, two-sided rows and bounds that x = 0 satisfies (feasible)."""
    return HardConstraints(n, A=rng.standard_normal((1, n)), b=np.zeros(1), C=rng.standard_normal((2, n)),
                           l=-0.2 * np.ones(2), u=0.3 * np.ones(2), lb=-0.5 * np.ones(n), ub=0.5 * np.ones(n))  # fmt: skip


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("solver,box", [("daqp", False), ("proxqp", False), ("daqp", True)])
def test_final_solution_is_lexicographic_under_hard_constraints(seed, solver, box):
    """Equalities and inequalities at every level, level 1 infeasible with level 0; hard
    equalities, two-sided rows and bounds: no point keeps a higher level as good and does
    better at a lower one (SLSQP certificate on the final x), and the hard rows hold."""
    rng = np.random.default_rng(seed)
    n = 7
    levels = random_levels(rng, n, [(1, 3), (2, 2), (3, 1)])
    levels[1].h -= 3.0  # level 1's inequalities conflict with level 0's: relaxed
    hard = hard_rows(rng, n)
    options = {"eps_abs": 1e-11} if solver == "proxqp" else {}  # a lower level amplifies a higher one's tolerance
    res = solve_hierarchy(levels, hard, HierarchyWorkspace(solver, options=options, equality_box=box), damping=1e-12)
    assert res.ok and hard.violation(res.x) < 1e-7
    gaps = lexicographic_gaps(levels, hard, res.x)
    # bar: the certificate may exploit a higher level's solver tolerance (1e-10 in cost) times
    # the sensitivity of the lower level's cost to it (up to ~1e4 on these random problems)
    assert np.all(gaps < 1e-5), gaps
    assert res.relaxed[1]


def test_certificate_catches_a_lower_level_breaking_a_higher_one():
    """The oracle can fail: the last level solved alone (hierarchy ignored), or the cascade's
    answer moved along the last level's descent direction, breaks a higher level and is caught."""
    rng = np.random.default_rng(3)
    n = 7
    levels = random_levels(rng, n, [(1, 3), (2, 2), (3, 1)])
    hard = hard_rows(rng, n)
    res = solve_hierarchy(levels, hard, HierarchyWorkspace("daqp"), damping=1e-12)
    alone = solve_hierarchy(levels[-1:], hard, HierarchyWorkspace("daqp"), damping=1e-12).x
    assert lexicographic_gaps(levels, hard, alone)[:2].max() > 1e-4
    last = levels[-1]
    step = -(last.A.T @ (last.A @ res.x - last.b))
    worse = res.x + 1e-2 * step / np.linalg.norm(step)
    if hard.violation(worse) < 1e-9:
        assert level_cost(last, worse) < level_cost(last, res.x)  # better for the last level ...
        assert lexicographic_gaps(levels, hard, worse)[:2].max() > 1e-8  # ... at a higher level's expense


def test_pinned_route_equals_cascade_when_higher_levels_are_feasible():
    rng = np.random.default_rng(12)
    n = 10
    levels = random_levels(rng, n, [(3, 2), (3, 0), (6, 0)])
    for lv in levels:
        lv.b *= 0.01  # small steps: no bound active
        lv.h = np.abs(lv.h) + 1.0  # inequalities inactive
    hard = HardConstraints.bounds(-np.ones(n), np.ones(n))
    cascade = solve_hierarchy(levels, hard, HierarchyWorkspace("daqp", pinned_first=False), damping=1e-9)
    pinned = solve_hierarchy(levels, hard, HierarchyWorkspace("daqp"), damping=1e-9)
    closed = solve_hierarchy_closed_form(levels, hard, damping=1e-9)
    assert pinned.route == "pinned" and cascade.route == "cascade" and closed.route == "closed_form"
    np.testing.assert_allclose(closed.x, cascade.x, atol=1e-8)
    np.testing.assert_allclose(pinned.residuals[:2], 0.0, atol=1e-9)  # feasible higher levels: residual 0
    np.testing.assert_allclose(pinned.x, cascade.x, atol=1e-6)  # = cascade up to its damping
    # an active bound: the closed form declines
    assert solve_hierarchy_closed_form(levels, HardConstraints.bounds(-1e-4 * np.ones(n), 1e-4 * np.ones(n)), 1e-9) is None


def test_closed_form_with_hard_equalities_matches_cascade():
    rng = np.random.default_rng(13)
    n = 9
    levels = random_levels(rng, n, [(2, 0), (3, 0), (6, 0)])
    hard = HardConstraints(n, A=rng.standard_normal((2, n)), b=0.01 * rng.standard_normal(2))
    closed = solve_hierarchy_closed_form(levels, hard, damping=1e-10)
    cascade = solve_hierarchy(levels, hard, HierarchyWorkspace("daqp", pinned_first=False), damping=1e-10)
    np.testing.assert_allclose(hard.A @ closed.x, hard.b, atol=1e-10)
    np.testing.assert_allclose(closed.x, cascade.x, atol=1e-7)


def test_infeasible_hard_constraints_are_reported_not_nan():
    n = 3
    hard = HardConstraints(n, C=np.array([[1.0, 1.0, 0]]), l=np.ones(1), ub=0.4 * np.ones(n))  # x0 + x1 >= 1, x <= 0.4
    levels = [LevelRows(np.eye(n), np.ones(n), np.zeros((0, n)), np.zeros(0))]
    res = solve_hierarchy(levels, hard, HierarchyWorkspace("daqp"))
    assert res.status == "infeasible" and not res.ok and np.all(np.isfinite(res.x))


def test_daqp_native_hierarchy_matches_reference_and_keeps_hard_rows():
    rng = np.random.default_rng(18)
    n = 10
    As = [rng.standard_normal((m, n)) for m in (4, 3, 2)]
    bs = [rng.standard_normal(m) for m in (4, 3, 2)]
    levels = [LevelRows(A, b, np.zeros((0, n)), np.zeros(0)) for A, b in zip(As, bs)]
    res = solve_hierarchy_daqp(levels, HardConstraints(n))
    np.testing.assert_allclose(res.x, lexicographic_reference(As, bs, n), atol=1e-5)
    lb, ub = -0.1 * np.ones(n), 0.1 * np.ones(n)
    hard = HardConstraints(n, A=rng.standard_normal((1, n)), b=np.zeros(1), lb=lb, ub=ub)
    res = solve_hierarchy_daqp(levels, hard)
    assert res.ok and hard.violation(res.x) < 1e-8
    exact = solve_hierarchy(levels, hard, HierarchyWorkspace("daqp"), damping=1e-12)
    # level 0 is infeasible within the bounds: DAQP freezes an approximate slack (documented)
    assert exact.residuals[0] - 1e-9 <= res.residuals[0] <= 1.01 * exact.residuals[0]


@pytest.mark.parametrize("pinned_first", [True, False])
def test_metric_modified_in_place_is_not_served_from_the_cache(pinned_first):
    """The Hessian cache is keyed on the metric's values: a metric array changed in place
    between two solves gives the answer of a fresh workspace (oracle), not the old one."""
    rng = np.random.default_rng(21)
    n = 6
    levels = random_levels(rng, n, [(2, 0), (2, 0)])  # the last level leaves 2 free directions
    hard = HardConstraints.bounds(-10 * np.ones(n), 10 * np.ones(n))
    metric = np.eye(n)
    ws = HierarchyWorkspace("daqp", pinned_first=pinned_first)
    first = solve_hierarchy(levels, hard, ws, damping=1e-2, metric=metric)
    metric[...] = np.diag(np.linspace(0.1, 10.0, n))  # in place: same id, new values
    again = solve_hierarchy(levels, hard, ws, damping=1e-2, metric=metric)
    fresh = solve_hierarchy(levels, hard, HierarchyWorkspace("daqp", pinned_first=pinned_first), damping=1e-2, metric=metric.copy())
    assert np.abs(first.x - fresh.x).max() > 1e-3  # the metric matters here
    np.testing.assert_allclose(again.x, fresh.x, atol=1e-9)


def degenerate_vertex(seed, n, m, r0):
    """``m`` hard rows through one vertex p (a cone around d: far more rows than variables
    active there), level 0 pulling through p along d (relaxed, optimum at the vertex or on a
    degenerate face of it), level 1 pulling elsewhere, level 2 a posture."""
    rng = np.random.default_rng(seed)
    p, d = rng.standard_normal(n), rng.standard_normal(n)
    d /= np.linalg.norm(d)
    a = 0.5 * rng.standard_normal((m, n))
    a += np.outer(1.0 - a @ d, d)  # a_i'd = 1: -d points into the cone (a feasible interior)
    a /= np.linalg.norm(a, axis=1)[:, None]
    hard = HardConstraints(n, C=a, l=np.full(m, -np.inf), u=a @ p)
    A0, A1 = rng.standard_normal((r0, n)), rng.standard_normal((2, n))
    none = (np.zeros((0, n)), np.zeros(0))
    levels = [LevelRows(A0, A0 @ (p + 3 * d), *none), LevelRows(A1, A1 @ (p + 3 * rng.standard_normal(n)), *none),
              LevelRows(np.eye(n), np.zeros(n), *none)]  # fmt: skip
    return levels, hard


def damped_cost(lv, y, damping):
    return level_cost(lv, y) + 0.5 * damping * float(y @ y)


def slsqp_level_residual(lv, hard, damping, x0, A=None, b=None):
    """Level ``lv``'s residual at the least damped cost over the hard rows (and ``A x = b``),
    by SLSQP from x0 and from 0 (scipy's sequential quadratic programming: another algorithm
    than the hierarchy's dual active set)."""
    from scipy.optimize import minimize

    cons = [{"type": "ineq", "fun": lambda y: hard.u - hard.C @ y, "jac": lambda y: -hard.C}]
    if A is not None:
        cons.append({"type": "eq", "fun": lambda y: A @ y - b, "jac": lambda y: A})
    best, residual = np.inf, np.nan
    for y0 in (x0, np.zeros_like(x0)):
        sol = minimize(lambda y: damped_cost(lv, y, damping), y0, jac=lambda y: lv.A.T @ (lv.A @ y - lv.b) + damping * y,
                       constraints=cons, method="SLSQP", options={"ftol": 1e-15, "maxiter": 2000})  # fmt: skip
        ok = hard.violation(sol.x) < 1e-9 and (A is None or np.abs(A @ sol.x - b).max() < 1e-9)
        if ok and damped_cost(lv, sol.x, damping) < best:
            best, residual = damped_cost(lv, sol.x, damping), lv.residual(sol.x)
    return residual


@pytest.mark.parametrize("n,m,r0", [(6, 30, 2), (10, 60, 4)])
def test_degenerate_vertices_are_never_falsely_infeasible_and_stay_strict(n, m, r0):
    """At a vertex where many more hard rows are active than there are variables, a lower
    level's QP (its pins plus the hard rows admit the higher level's answer) is solved, never
    declared infeasible or failed (without the face and proximal retries: 7 and 6 of these 30); the final x
    keeps the hard rows, level 0's least residual and, with level 0's rows where x has them,
    level 1's (SLSQP, another algorithm)."""
    mu = 1e-9
    for seed in range(30):
        levels, hard = degenerate_vertex(seed, n, m, r0)
        res = solve_hierarchy(levels, hard, HierarchyWorkspace("daqp", options={"primal_tol": 1e-8}, pinned_first=False), damping=mu)
        assert res.status == "solved", (seed, res.status)
        assert hard.violation(res.x) < 1e-9
        best0 = slsqp_level_residual(levels[0], hard, mu, res.x)
        best1 = slsqp_level_residual(levels[1], hard, mu, res.x, levels[0].A, levels[0].A @ res.x)
        assert res.residuals[0] == pytest.approx(best0, rel=1e-6, abs=1e-7), seed
        assert res.residuals[1] == pytest.approx(best1, rel=1e-6, abs=1e-7), seed


def test_skipping_a_missed_box_qp_keeps_every_answer():
    """A workspace whose levels' box QP misses (an inequality binds) and then would hit again
    answers each problem of a sequence as a fresh workspace does (the skip changes the route
    of a QP, never its answer)."""
    rng = np.random.default_rng(30)
    n = 8
    base = random_levels(rng, n, [(2, 2), (3, 0), (8, 0)])
    hard = HardConstraints.bounds(-np.ones(n), np.ones(n))
    ws = HierarchyWorkspace("daqp", pinned_first=False)
    for step in range(25):
        levels = [LevelRows(lv.A, 0.05 * lv.b * (1.0 + 0.1 * step), lv.G, lv.h - (3.0 if step < 12 else -3.0)) for lv in base]
        res = solve_hierarchy(levels, hard, ws, damping=1e-4)
        fresh = solve_hierarchy(levels, hard, HierarchyWorkspace("daqp", pinned_first=False), damping=1e-4)
        assert res.ok and fresh.ok
        np.testing.assert_allclose(res.x, fresh.x, atol=1e-8, err_msg=f"step {step}")
    assert ws.box_misses[("cascade", 0)] == 0  # the box QP was probed again and answered


def _check_result_fields(res, levels, route, iterations=None):
    assert res.route == route and not res.x.flags.writeable and res.x.dtype == np.float64
    assert res.residuals == tuple(lv.residual(res.x) for lv in levels)
    assert isinstance(res.iterations, int) and (iterations is None or res.iterations == iterations)
    assert isinstance(res.solve_time, float) and 0.0 <= res.solve_time < 3600.0


def test_closed_form_fields_and_default_damping():
    rng = np.random.default_rng(20)
    n = 10
    levels = random_levels(rng, n, [(3, 0), (3, 0), (6, 0)])  # 3 + 3 + 6 > 10: the last level in least squares
    res = solve_hierarchy_closed_form(levels, HardConstraints(n), damping=1e-12)
    _check_result_fields(res, levels, "closed_form", iterations=0)
    assert res.status == "solved" and res.relaxed == (False,) * 3
    ref = lexicographic_reference([lv.A for lv in levels], [lv.b for lv in levels], n)
    np.testing.assert_allclose(res.x, ref, atol=1e-9)
    # no damping by default: one square level is solved exactly
    sq = random_levels(rng, 3, [(3, 0)])
    np.testing.assert_allclose(solve_hierarchy_closed_form(sq, HardConstraints(3)).x, np.linalg.solve(sq[0].A, sq[0].b), rtol=1e-10)


def test_closed_form_damping_metric_and_hard_rows_match_the_cascade():
    # damping 0.05 on every level, 0.1 more on level 1, a diagonal metric and hard equalities:
    # the same damped level problems as the cascade (a second algorithm)
    rng = np.random.default_rng(21)
    n = 8
    levels = random_levels(rng, n, [(2, 0), (3, 0), (5, 0)])
    levels[1].damping = 0.1
    metric = np.diag(rng.uniform(0.5, 2.0, n))
    hard = HardConstraints(n, A=rng.standard_normal((2, n)), b=0.1 * rng.standard_normal(2))
    closed = solve_hierarchy_closed_form(levels, hard, damping=0.05, metric=metric)
    cascade = solve_hierarchy(levels, hard, HierarchyWorkspace("daqp", pinned_first=False), damping=0.05, metric=metric)
    assert closed is not None and cascade.route == "cascade"
    np.testing.assert_allclose(hard.A @ closed.x, hard.b, atol=1e-10)  # the hard rows exactly, undamped
    np.testing.assert_allclose(closed.x, cascade.x, atol=1e-7)
    # one level: x = (A'A + (mu + mu_k) M)^-1 A'b in closed form
    lv = levels[1]
    one = solve_hierarchy_closed_form([lv], HardConstraints(n), damping=0.05, metric=metric)
    np.testing.assert_allclose(one.x, np.linalg.solve(lv.A.T @ lv.A + 0.15 * metric, lv.A.T @ lv.b), rtol=1e-10)


def test_closed_form_rank_threshold_and_empty_levels():
    # level 0 = diag(2, s2), target 0; level 1 wants x2 = 1. The rank of level 0 (singular
    # values above rank_tol * max(1, s_max)) decides whether level 1 may move x2.
    hard = HardConstraints(2)
    up = LevelRows(np.array([[0.0, 1.0]]), np.ones(1), np.zeros((0, 2)), np.zeros(0))
    for s, kept in [((2.0, 0.15), False), ((2.0, 0.2), False), ((1.5, 0.17), True)]:
        top = LevelRows(np.diag(s), np.zeros(2), np.zeros((0, 2)), np.zeros(0))
        x = solve_hierarchy_closed_form([top, up], hard, rank_tol=0.1).x
        np.testing.assert_allclose(x, [0.0, 0.0] if kept else [0.0, 1.0], atol=1e-12)
    # a level without rows is skipped (no damping needed before a square level)
    empty = LevelRows(np.zeros((0, 2)), np.zeros(0), np.zeros((0, 2)), np.zeros(0))
    square = LevelRows(np.eye(2), np.array([0.0, 1.0]), np.zeros((0, 2)), np.zeros(0))
    x = solve_hierarchy_closed_form([empty, square], hard).x
    np.testing.assert_allclose(x, [0.0, 1.0], atol=1e-12)


def test_daqp_route_fields_and_statuses():
    rng = np.random.default_rng(22)
    n = 7
    levels = random_levels(rng, n, [(1, 3), (2, 2), (3, 1)])
    levels[1].h -= 3.0  # level 1's inequalities conflict with level 0's: relaxed
    res = solve_hierarchy_daqp(levels, hard_rows(rng, n))
    _check_result_fields(res, levels, "daqp_hierarchical")
    assert res.status == "solved" and res.iterations > 0
    assert res.relaxed == tuple(lv.violation(res.x) > 1e-7 for lv in levels) and res.relaxed[1]


def _bounded_hierarchy(seed=0, n=10):
    """Bounds only (no hard rows); level 0 cannot hold within them, so DAQP needs several
    active-set iterations (12 here)."""
    rng = np.random.default_rng(seed)
    levels = [LevelRows(rng.standard_normal((me, n)), rng.standard_normal(me), rng.standard_normal((mi, n)),
                        rng.standard_normal(mi) - 0.5) for me, mi in [(2, 4), (3, 3), (4, 2)]]  # fmt: skip
    return levels, HardConstraints.bounds(-0.3 * np.ones(n), 0.3 * np.ones(n))


def test_daqp_route_never_reports_infeasible_hard_constraints_solved():
    n = 3
    hard = HardConstraints(n, C=np.array([[1.0, 1.0, 0]]), l=np.ones(1), ub=0.4 * np.ones(n))  # x0 + x1 >= 1, x <= 0.4
    levels = [LevelRows(np.eye(n), np.ones(n), np.zeros((0, n)), np.zeros(0))]
    res = solve_hierarchy_daqp(levels, hard)
    assert res.status == "infeasible" and not res.ok and np.all(np.isfinite(res.x))


def test_daqp_route_stopped_by_its_iteration_bound_is_not_solved():
    levels, hard = _bounded_hierarchy()
    full = solve_hierarchy_daqp(levels, hard)
    assert full.status == "solved" and full.iterations > 1
    res = solve_hierarchy_daqp(levels, hard, max_iter=1)
    assert res.status == "max_iter" and not res.ok and hard.violation(res.x) <= 1e-12


def test_daqp_route_with_bounds_only_relaxes_level_zero_like_the_cascade():
    # without hard rows the bounds alone are DAQP's hard level: level 0 is still a soft level
    levels, hard = _bounded_hierarchy()
    res = solve_hierarchy_daqp(levels, hard)
    exact = solve_hierarchy(levels, hard, HierarchyWorkspace("daqp", pinned_first=False), damping=1e-12)
    assert res.status == "solved" and exact.status == "solved" and hard.violation(res.x) < 1e-8
    assert exact.residuals[0] - 1e-9 <= res.residuals[0] <= 1.01 * exact.residuals[0]  # DAQP's approximate slack
    # a feasible hierarchy with a unique answer (2 + 3 + 5 = n rows, all inside the bounds): the cascade's x
    rng = np.random.default_rng(3)
    n = 10
    levels = [LevelRows(rng.standard_normal((m, n)), 0.05 * rng.standard_normal(m), np.zeros((0, n)), np.zeros(0)) for m in (2, 3, 5)]
    x_star = np.linalg.solve(np.vstack([lv.A for lv in levels]), np.concatenate([lv.b for lv in levels]))
    hard = HardConstraints.bounds(-np.abs(x_star) - 0.1, np.abs(x_star) + 0.1)
    res = solve_hierarchy_daqp(levels, hard)
    cascade = solve_hierarchy(levels, hard, HierarchyWorkspace("daqp", pinned_first=False), damping=1e-12)
    assert res.status == "solved" and cascade.status == "solved"
    np.testing.assert_allclose(res.x, cascade.x, atol=1e-5)
    np.testing.assert_allclose(res.x, x_star, atol=1e-5)


def siciliano_slotine(As, bs, n, rcond=1e-10):
    """The classical recursive task-priority solution with projectors and pseudo-inverses
    (Siciliano & Slotine 1991): x_k = x_{k-1} + (A_k P_{k-1})^+ (b_k - A_k x_{k-1})."""
    x, P = np.zeros(n), np.eye(n)
    for A, b in zip(As, bs):
        if np.linalg.norm(P, 2) < 1e-8:
            break  # no freedom left: P is rounding noise, whose relative pseudo-inverse would blow up
        J = np.linalg.pinv(A @ P, rcond=rcond)
        x = x + J @ (b - A @ x)
        P = P - J @ A @ P
    return x


def rank_deficient_levels(rng, n, shapes):
    """Levels (rows, rank) with A = (rows x rank)(rank x n): exactly rank deficient."""
    return [LevelRows(rng.standard_normal((m, r)) @ rng.standard_normal((r, n)), rng.standard_normal(m), np.zeros((0, n)),
                      np.zeros(0)) for m, r in shapes]  # fmt: skip


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("n,shapes", [(6, [(2, 2), (3, 2)]), (8, [(3, 2), (4, 2), (5, 3)]), (10, [(2, 1), (6, 4), (4, 4), (3, 2)])])
def test_closed_form_undamped_is_the_minimum_norm_hierarchical_solution(seed, n, shapes):
    rng = np.random.default_rng(seed)
    levels = rank_deficient_levels(rng, n, shapes)
    res = solve_hierarchy_closed_form(levels, HardConstraints(n))  # damping 0 by default
    assert res is not None and res.status == "solved"
    ref = siciliano_slotine([lv.A for lv in levels], [lv.b for lv in levels], n)
    np.testing.assert_allclose(res.x, ref, atol=1e-8)
    # with rank-deficient hard equalities (consistent): they come first, exactly
    A_h = rng.standard_normal((2, 1)) @ rng.standard_normal((1, n))
    hard = HardConstraints(n, A=A_h, b=A_h @ rng.standard_normal(n))
    res = solve_hierarchy_closed_form(levels, hard)
    ref = siciliano_slotine([A_h] + [lv.A for lv in levels], [hard.b] + [lv.b for lv in levels], n)
    np.testing.assert_allclose(res.x, ref, atol=1e-8)
    cascade = solve_hierarchy(levels, hard, HierarchyWorkspace("daqp", pinned_first=False), damping=1e-12)
    for lv, r in zip(levels, cascade.residuals):
        assert lv.residual(res.x) <= r + 1e-6


def test_closed_form_damped_on_rank_deficient_levels_matches_the_cascade():
    rng = np.random.default_rng(7)
    n = 8
    levels = rank_deficient_levels(rng, n, [(3, 2), (4, 2), (5, 3)])
    closed = solve_hierarchy_closed_form(levels, HardConstraints(n), damping=1e-2)
    cascade = solve_hierarchy(levels, HardConstraints(n), HierarchyWorkspace("daqp", pinned_first=False), damping=1e-2)
    np.testing.assert_allclose(closed.x, cascade.x, atol=1e-7)
