"""DAQP's native hierarchical QP against the exact lexicographic reference (feasible levels)."""

import numpy as np
from ik_support import lexicographic_reference

from occtrl.ik import DaqpHierarchical, LevelRows


def test_feasible_hierarchy_matches_reference():
    rng = np.random.default_rng(18)
    n = 10
    As = [rng.standard_normal((m, n)) for m in (4, 3, 2)]
    bs = [rng.standard_normal(m) for m in (4, 3, 2)]
    levels = [LevelRows(A, b, np.zeros((0, n)), np.zeros(0)) for A, b in zip(As, bs)]
    inf = np.full(n, np.inf)
    x = DaqpHierarchical().solve(levels, -inf, inf)
    ref = lexicographic_reference(As, bs, n)
    np.testing.assert_allclose(x, ref, atol=1e-5)


def test_bounds_hold():
    rng = np.random.default_rng(19)
    n = 6
    levels = [LevelRows(rng.standard_normal((3, n)), 3 * rng.standard_normal(3), np.zeros((0, n)), np.zeros(0))]
    lb, ub = -0.1 * np.ones(n), 0.1 * np.ones(n)
    x = DaqpHierarchical().solve(levels, lb, ub)
    assert np.all(x >= lb - 1e-9) and np.all(x <= ub + 1e-9)
