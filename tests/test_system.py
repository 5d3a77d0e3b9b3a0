
import numpy as np
import pytest
import scipy.linalg

from occtrl.control import Integrator, LinearSystem
from occtrl.exceptions import InputError


@pytest.mark.parametrize("dim, order, dt", [(1, 1, 0.1), (2, 2, 0.01), (3, 3, 0.05), (2, 4, 0.2)])
def test_integrator_is_exact_discretization(dim, order, dt):
    # continuous chain of integrators: d/dt [x, dx, ...] = [dx, ..., u]
    n = dim * order
    Ac = np.kron(np.eye(order, k=1), np.eye(dim))
    Bc = np.kron(np.eye(order)[:, -1:], np.eye(dim))
    M = np.zeros((n + dim, n + dim))
    M[:n, :n], M[:n, n:] = Ac, Bc
    E = scipy.linalg.expm(M * dt)
    s = Integrator(dim, order, dt)
    np.testing.assert_allclose(s.A, E[:n, :n], atol=1e-13)
    np.testing.assert_allclose(s.B, E[:n, n:], atol=1e-13)
    z = LinearSystem.from_continuous(Ac, Bc, dt, "zoh")
    np.testing.assert_allclose(z.A, s.A, atol=1e-13)
    np.testing.assert_allclose(z.B, s.B, atol=1e-13)
    assert s.position_dims() == list(range(dim))


def test_simulate_constant_acceleration_closed_form():
    s = Integrator(dim=2, order=2, dt=0.1)
    a = np.array([1.0, -2.0])
    x = s.simulate(np.array([0.0, 1.0, 0.5, 0.0]), np.tile(a, (10, 1)))
    t = 0.1 * np.arange(11)[:, None]
    np.testing.assert_allclose(x[:, :2], np.array([0.0, 1.0]) + np.array([0.5, 0.0]) * t + 0.5 * a * t**2, atol=1e-12)
    np.testing.assert_allclose(x[:, 2:], np.array([0.5, 0.0]) + a * t, atol=1e-12)


def test_time_varying_simulate_and_euler():
    rng = np.random.default_rng(0)
    A, B = rng.normal(size=(5, 3, 3)), rng.normal(size=(5, 3, 1))
    s = LinearSystem(A, B)
    x0, u = rng.normal(size=3), rng.normal(size=(5, 1))
    x = s.simulate(x0, u)
    ref = [x0]
    for t in range(5):
        ref.append(A[t] @ ref[-1] + B[t] @ u[t])
    np.testing.assert_allclose(x, np.array(ref), atol=1e-12)
    e = LinearSystem.from_continuous(np.eye(2), np.ones((2, 1)), 0.1, "euler")
    np.testing.assert_allclose(e.A, 1.1 * np.eye(2))
    with pytest.raises(InputError, match="horizon"):
        s.matrices(10)


def test_system_bad_inputs():
    with pytest.raises(InputError):
        LinearSystem(np.eye(3), np.ones((2, 1)))
    with pytest.raises(InputError):
        Integrator(dim=0)
    with pytest.raises(InputError, match="x0"):
        Integrator(2).simulate(np.array([np.nan, 0, 0, 0]), np.zeros((3, 2)))
    with pytest.raises(InputError, match="method"):
        LinearSystem.from_continuous(np.eye(2), np.ones((2, 1)), 0.1, "rk4")


def test_sizes_and_time_steps_are_checked():
    # issue 15 (catalogue): Integrator(None) / ("abc") reached int(), dt=1e300 overflowed in
    # dt**order, LinearSystem kept dt=nan
    for kw in (dict(dim=None), dict(dim="abc"), dict(dim=float("inf")), dict(dim=10**9), dict(order=2.5), dict(dt=1e300),
               dict(dt="abc"), dict(dt=np.nan)):
        with pytest.raises(InputError, match="Integrator"):
            Integrator(**{"dim": 2, **kw})
    for dt in (np.nan, np.inf, -1.0, 0.0, "abc"):
        with pytest.raises(InputError, match="dt"):
            LinearSystem(np.eye(2), np.ones((2, 1)), dt=dt)
    assert LinearSystem(np.eye(2), np.ones((2, 1)), dt=np.float64(0.1)).dt == 0.1
