"""LIPM: exact discretization against the matrix exponential, the flow against an ODE
solver, the capture point's first-order dynamics."""

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

from occtrl.control import LIPM
from occtrl.exceptions import InputError


def continuous(model):
    """d/dt [c, c', p] = [[0, I, 0], [w^2 I, 0, -w^2 I], [0, 0, 0]] [c, c', p]."""
    w2, I2, Z = model.omega**2, np.eye(2), np.zeros((2, 2))
    return np.block([[Z, I2, Z], [w2 * I2, Z, -w2 * I2], [Z, Z, Z]])


@pytest.mark.parametrize("dt", [0.001, 0.02, 0.3])
def test_matrices_are_the_exact_zero_order_hold(dt):
    model = LIPM(0.877)
    E = scipy.linalg.expm(continuous(model) * dt)
    A, B = model.matrices(dt)
    np.testing.assert_allclose(A, E[:4, :4], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(B, E[:4, 4:], rtol=1e-12, atol=1e-14)
    sys = model.system(dt)
    assert sys.n == 4 and sys.m == 2 and sys.dt == dt


def test_flow_matches_an_ode_solver_and_the_capture_point_diverges_from_the_cop():
    model = LIPM(0.9, gravity=9.8)
    x0, p = np.array([0.02, -0.01, 0.3, 0.1]), np.array([0.05, 0.02])
    taus = np.linspace(0.0, 0.8, 9)
    ode = solve_ivp(lambda t, s: np.r_[s[2:], model.omega**2 * (s[:2] - p)], (0, 0.8), x0, t_eval=taus, rtol=1e-12, atol=1e-14)
    c, cd, cdd = model.flow(x0, p, taus)
    np.testing.assert_allclose(c, ode.y[:2].T, atol=1e-10)
    np.testing.assert_allclose(cd, ode.y[2:].T, atol=1e-10)
    np.testing.assert_allclose(cdd, model.acceleration(c, p), atol=1e-12)
    xi = model.capture_point(np.column_stack([c, cd]))
    # xi(t) - p = e^{w t} (xi_0 - p)
    np.testing.assert_allclose(xi - p, np.exp(model.omega * taus)[:, None] * (model.capture_point(x0) - p), atol=1e-10)
    one = model.flow(x0, p, 0.3)
    assert one[0].shape == (2,)


def test_bad_input():
    with pytest.raises(InputError, match="height"):
        LIPM(0.0)
    with pytest.raises(InputError, match="dt"):
        LIPM(1.0).matrices(-0.1)
    with pytest.raises(InputError, match="state"):
        LIPM(1.0).capture_point(np.zeros(3))


def test_height_must_be_a_number_above_a_millimetre():
    # issue 15 (catalogue): height=None a raw TypeError, 1e-300 an OverflowError in the
    # pendulum's exponentials
    for h in (None, "abc", 1e-300, 0.0, np.nan):
        with pytest.raises(InputError, match="LIPM height"):
            LIPM(h)
