"""The closed form of the pinned route and the primal cascade against occtrl.qp's QPs and
qpOASES on random strict hierarchies with two-sided hard rows (Gaussian data, 10 variables),
and the small linear algebra under them."""

from __future__ import annotations

import numpy as np
import pytest

from occtrl.inverse_dynamics import solve_pinned_closed_form, solve_primal_cascade
from occtrl.inverse_dynamics._linalg import equality_qp, independent_rows
from occtrl.qp import HardConstraints, HierarchyWorkspace, LevelRows, QPProblem, solve_hierarchy, solve_qp

N = 10


def problem(seed, target=1.0, width=1.0):
    """Levels of 2, 3 and 8 rows; 20 two-sided hard rows holding x = 0 (width: their half
    range); ``target`` scales level 0's right-hand side (large: level 0 relaxed)."""
    rng = np.random.default_rng(seed)
    levels = [LevelRows(rng.standard_normal((m, N)), s * rng.standard_normal(m), np.zeros((0, N)), np.zeros(0))
              for m, s in ((2, target), (3, 1.0), (8, 1.0))]  # fmt: skip
    C = rng.standard_normal((20, N))
    hard = HardConstraints(N, C=C, l=-width * rng.uniform(0.5, 1.5, 20), u=width * rng.uniform(0.5, 1.5, 20))
    return levels, hard


def engine(levels, hard, pinned_first=True):
    return solve_hierarchy(levels, hard, HierarchyWorkspace("daqp", options={"primal_tol": 1e-10}, pinned_first=pinned_first), 1e-8)


@pytest.mark.parametrize("seed", range(6))
def test_closed_form_is_the_pinned_route(seed):
    """Where the higher levels are achievable (the engine's pinned route answers), the closed
    form gives its answer, inequalities active or not."""
    found = 0
    for width in (10.0, 0.3, 0.1):
        levels, hard = problem(seed, width=width)
        ref = engine(levels, hard)
        res, W = solve_pinned_closed_form(levels, hard, 1e-8, np.eye(N))
        if ref.route != "pinned":
            continue
        assert res is not None, width
        found += 1
        np.testing.assert_allclose(res.x, ref.x, atol=1e-6 * (1 + np.abs(ref.x).max()))
        assert hard.violation(res.x) < 1e-8
        assert len(W) == int(np.sum((np.abs(hard.C @ res.x - hard.u) < 1e-8) | (np.abs(hard.C @ res.x - hard.l) < 1e-8)))
    assert found


@pytest.mark.parametrize("seed", range(6))
def test_closed_form_declines_a_relaxed_level(seed):
    levels, hard = problem(seed, target=100.0, width=0.3)
    assert engine(levels, hard).route == "cascade"  # level 0 cannot reach its target
    res, _ = solve_pinned_closed_form(levels, hard, 1e-8, np.eye(N))
    assert res is None


@pytest.mark.parametrize("seed", range(8))
def test_primal_cascade_is_the_cascade(seed):
    """Level 0 relaxed by the hard rows (its optimum on several of them): the primal cascade's
    levels match a brute-force cascade by qpOASES (pins within 1e-9) and the engine's."""
    levels, hard = problem(seed, target=100.0, width=0.3)
    res = solve_primal_cascade(levels, hard, HierarchyWorkspace("daqp", options={"primal_tol": 1e-10}), 1e-8, np.eye(N))
    assert res is not None and hard.violation(res.x) < 1e-8
    C, l, u = hard.C, hard.l, hard.u
    for k, lv in enumerate(levels):
        P = lv.A.T @ lv.A + 1e-8 * np.eye(N)
        ref = solve_qp(QPProblem(P, -lv.A.T @ lv.b, C=C, l=l, u=u), "qpoases")
        assert ref.status == "solved"
        assert res.residuals[k] == pytest.approx(lv.residual(ref.x), rel=1e-6, abs=1e-8), k
        p = lv.A @ ref.x
        C, l, u = np.vstack([C, lv.A]), np.r_[l, p - 1e-9], np.r_[u, p + 1e-9]
    cascade = engine(levels, hard, pinned_first=False)
    if cascade.ok:
        np.testing.assert_allclose(res.residuals, cascade.residuals, rtol=1e-6, atol=1e-8)


def test_equality_qp_and_independent_rows():
    rng = np.random.default_rng(0)
    L = rng.standard_normal((N, N))
    H = L @ L.T + 1e-6 * np.eye(N)  # nearly singular: the nullspace method keeps its accuracy
    g, P = rng.standard_normal(N), rng.standard_normal((4, N))
    r = rng.standard_normal(4)
    x, lam = equality_qp(H, g, P, r)
    K = np.block([[H, P.T], [P, np.zeros((4, 4))]])
    ref = np.linalg.solve(K, np.r_[g, r])
    np.testing.assert_allclose(x, ref[:N], atol=1e-8)
    np.testing.assert_allclose(lam, ref[N:], atol=1e-8)
    assert equality_qp(H, g, np.vstack([P, P[0] + P[1]]), np.r_[r, r[0] + r[1]]) is None  # dependent rows
    rows = np.vstack([P[:2].sum(0), rng.standard_normal(N), 2 * P[3], rng.standard_normal(N)])
    keep = independent_rows(P, rows)
    assert keep.tolist() == [1, 3]  # rows 0 and 2 lie in P's row space
    assert np.linalg.matrix_rank(np.vstack([P, rows[keep]])) == 4 + len(keep)
