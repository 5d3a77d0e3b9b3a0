"""FlywheelLIPM: the exact zero-order hold against the matrix exponential of the continuous
model, the CMP as the point the CoM is pushed from, momentum units round trip; BalanceMPC on
it: the flywheel's bounds and rest kept, the CoP in the polygon, a capture region larger than
the LIPM's by at most the bang-bang bound."""

import math

import numpy as np
import pytest
import scipy.linalg

from occtrl.control import LIPM, BalanceMPC, FlywheelLIPM, SupportPolygon
from occtrl.exceptions import InputError

MODEL = FlywheelLIPM(0.877, 90.27, momentum_limit=15.0, torque_limit=100.0, angle_limit=3.0)


def feet() -> SupportPolygon:
    centers = np.array([[-0.0142, 0.0866, 0.0], [-0.0142, -0.0834, 0.0]])
    return SupportPolygon.from_rectangles(centers, np.stack([np.eye(3)] * 2), np.array([[0.1056, 0.0621]] * 2))


@pytest.mark.parametrize("dt", [0.005, 0.02, 0.1])
def test_matrices_are_the_exact_zero_order_hold(dt):
    w2 = MODEL.omega**2
    Ac, Bc = np.zeros((8, 8)), np.zeros((8, 4))  # x = [c, c', lambda, phi], u = [p, delta]
    Ac[0:2, 2:4] = np.eye(2)
    Ac[2:4, 0:2] = w2 * np.eye(2)
    Ac[6:8, 4:6] = np.eye(2)
    Bc[2:4, 0:2] = Bc[2:4, 2:4] = -w2 * np.eye(2)  # c'' = w^2 (c - p - delta)
    Bc[4:6, 2:4] = np.eye(2)  # lambda' = delta
    M = scipy.linalg.expm(dt * np.block([[Ac, Bc], [np.zeros((4, 12))]]))
    A, B = MODEL.matrices(dt)
    np.testing.assert_allclose(A, M[:8, :8], atol=1e-12)
    np.testing.assert_allclose(B, M[:8, 8:], atol=1e-12)


def test_flow_is_the_lipm_about_the_cmp_and_units_round_trip():
    x = np.array([0.01, -0.02, 0.3, 0.1, 0.002, 0.0, 0.0, 0.0])
    u = np.array([0.05, 0.0, 0.03, -0.01])
    c, cd, cdd = MODEL.flow(x, u, 0.07)
    c2, cd2, cdd2 = LIPM(0.877).flow(x[:4], u[:2] + u[2:], 0.07)
    np.testing.assert_allclose(np.r_[c, cd, cdd], np.r_[c2, cd2, cdd2])
    L = np.array([3.0, -7.0, 1.0])
    lam = MODEL.to_lambda(L)
    np.testing.assert_allclose(lam, [-7.0 / (90.27 * 9.81), -3.0 / (90.27 * 9.81)])  # [L_y, -L_x] / (m g)
    np.testing.assert_allclose(MODEL.to_momentum(lam), L[:2])
    with pytest.raises(InputError):
        FlywheelLIPM(0.877, 90.0, momentum_limit=-1.0, torque_limit=1.0, angle_limit=1.0)


def test_plan_keeps_the_bounds_the_rest_and_the_polygon():
    mpc = BalanceMPC(MODEL, feet(), horizon=1.6, dt=0.04, target=[-0.003, 0.0015], momentum_weight=1.0, angle_weight=10.0,
                     offset_weight=10.0)  # fmt: skip
    lam_max, delta_max, phi_max = MODEL.limits
    inner = mpc.polygon.shrunk(mpc.margin)
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = np.r_[rng.normal(scale=0.02, size=2), rng.normal(scale=0.15, size=2), np.zeros(4)]
        plan = mpc.solve(0.0, x)
        if not plan.ok:
            continue
        assert np.all(inner.distance(plan.cop) <= 1e-8)
        assert np.all(np.abs(plan.inputs[:, 2:]) <= delta_max + 1e-9)
        assert np.all(np.abs(plan.states[1:, 4:6]) <= lam_max + 1e-9)
        assert np.all(np.abs(plan.states[1:, 6:8]) <= phi_max + 1e-9)
        np.testing.assert_allclose(plan.states[-1, 4:6], 0.0, atol=1e-8)  # the flywheel at rest at the end
        np.testing.assert_allclose(plan.cmp, plan.cop + plan.inputs[:, 2:])


def test_flywheel_captures_beyond_the_polygon_by_at_most_the_bang_bang_bound():
    """Along +x from rest at the CoM target: the LIPM's capture region ends at the front edge;
    with the flywheel the largest capturable velocity is larger, but its capture point lies
    at most ``delta_max (1 - e^{-w T1})^2`` beyond (Pratt et al. 2006; T1 from the
    momentum and angle bounds is at most the horizon)."""
    poly = feet()
    lipm = BalanceMPC(LIPM(0.877), poly, horizon=1.6, dt=0.04, target=[-0.003, 0.0015], margin=0.0)
    fly = BalanceMPC(MODEL, poly, horizon=1.6, dt=0.04, target=[-0.003, 0.0015], margin=0.0)
    w, front = MODEL.omega, poly.vertices[:, 0].max()

    def largest(mpc, n):
        lo, hi = 0.0, 2.0
        for _ in range(30):
            v = 0.5 * (lo + hi)
            x = np.r_[-0.003, 0.0015, v, 0.0, np.zeros(n - 4)]
            lo, hi = (v, hi) if mpc.solve(0.0, x).capturable else (lo, v)
        return lo

    v_lipm, v_fly = largest(lipm, 4), largest(fly, 8)
    np.testing.assert_allclose(-0.003 + v_lipm / w, front, atol=1e-6)
    assert v_fly > v_lipm * 1.01
    T1 = 1.6
    assert -0.003 + v_fly / w - front <= MODEL.limits[1] * (1 - math.exp(-w * T1)) ** 2 + 1e-9

