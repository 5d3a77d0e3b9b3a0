"""The Farkas certificate of infeasibility (occtrl.qp.infeasibility) against closed forms."""

import numpy as np
import pytest
from test_qp import small_infeasible_qps

from occtrl.qp.infeasibility import certifies_infeasible, infeasibility_radius


def test_farkas_radius_is_the_distance_to_a_half_space():
    """Rows violated at x prove no feasible point within a radius: for x = 0 outside the
    half-space a'x >= c that radius is its distance c / |a| (closed form); a certificate
    of infeasibility has an infinite one; a feasible x proves nothing."""
    n = 4
    a = np.array([1.0, 2.0, -2.0, 0.5])
    no_eq = (np.zeros((0, n)), np.zeros(0))
    free = (np.full(n, -np.inf), np.full(n, np.inf))
    rad = infeasibility_radius(np.zeros(n), *no_eq, a[None], np.array([3.0]), np.array([np.inf]), *free)
    assert rad == pytest.approx(3.0 / np.linalg.norm(a), rel=1e-12)
    assert not certifies_infeasible(np.zeros(n), *no_eq, a[None], np.array([3.0]), np.array([np.inf]), *free)
    p = small_infeasible_qps()["rows_vs_bounds"]
    x_least = np.array([7, 7, 0]) / 15  # the least-squares violation point of that QP
    assert infeasibility_radius(x_least, p.A, p.b, p.C, p.l, p.u, p.lb, p.ub) > 1e8
    x_ok = np.array([0.4, 0.4, 0.0])  # within the bounds, violates the row only: no proof
    assert infeasibility_radius(x_ok, p.A, p.b, p.C, p.l, p.u, np.full(3, -np.inf), np.full(3, 1.0)) < 1.0
