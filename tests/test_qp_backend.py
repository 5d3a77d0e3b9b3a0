"""QP backends (proxsuite, OSQP, DAQP): same answers, KKT conditions, warm restarts."""

import numpy as np
import pytest

from occtrl.exceptions import UnknownNameError
from occtrl.ik import make_backend

NAMES = ["proxsuite", "osqp", "daqp"]


def random_qp(rng, n=10, me=3, mi=4):
    M = rng.standard_normal((n, n))
    H = M @ M.T + 0.1 * np.eye(n)
    g = 3 * rng.standard_normal(n)
    x0 = rng.uniform(-0.2, 0.2, n)
    A = rng.standard_normal((me, n))
    C = rng.standard_normal((mi, n))
    lb, ub = -0.3 * np.ones(n), 0.3 * np.ones(n)
    lb[0] = -np.inf
    return H, g, A, A @ x0, C, C @ x0 + 0.05, lb, ub


def kkt_ok(x, H, g, A, b, C, u, lb, ub, tol=1e-5):
    """Primal feasibility and optimality: no feasible descent direction (checked by a
    projected-gradient step of the exact KKT system with the active set of x)."""
    if np.abs(A @ x - b).max(initial=0) > tol or (C @ x - u).max(initial=-1) > tol:
        return False
    if (lb - x).max() > tol or (x - ub).max() > tol:
        return False
    act_c = C @ x >= u - 1e-6
    act_b = (x <= lb + 1e-6) | (x >= ub - 1e-6)
    E = np.vstack([A, C[act_c], np.eye(len(x))[act_b]])
    # multipliers of the active set from least squares; stationarity residual must vanish
    lam = np.linalg.lstsq(E.T, -(H @ x + g), rcond=None)[0]
    return np.abs(E.T @ lam + H @ x + g).max() < 1e-4


@pytest.mark.parametrize("seed", range(4))
def test_backends_agree_and_satisfy_kkt(seed):
    rng = np.random.default_rng(seed)
    qp = random_qp(rng)
    xs = {}
    for name in NAMES:
        be = make_backend(name)
        be.solve(*qp)
        H, g, *rest = qp
        xs[name] = be.solve(H, 1.01 * g, *rest)  # second solve: update + warm start
        assert be.ok
        assert kkt_ok(xs[name], H, 1.01 * g, *rest)
    for name in NAMES:
        np.testing.assert_allclose(xs[name], xs["daqp"], atol=1e-5)


def test_no_equalities_no_inequalities():
    rng = np.random.default_rng(9)
    H, g, *_, lb, ub = random_qp(rng)
    E = np.zeros((0, len(g)))
    xs = [make_backend(n).solve(H, g, E, np.zeros(0), E, np.zeros(0), lb, ub) for n in NAMES]
    for x in xs:
        np.testing.assert_allclose(x, xs[2], atol=1e-6)


def test_unknown_backend():
    with pytest.raises(UnknownNameError, match="osqp"):
        make_backend("osq")
