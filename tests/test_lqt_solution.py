"""The LQT policy u_t = k_t - K_t x (occtrl/control/lqt_solution.py)."""

import numpy as np
import pytest

import occtrl as oc
from occtrl.exceptions import InputError


def _solution():
    T, n = 20, 4
    mu = np.zeros((T, n))
    mu[:, 0] = np.linspace(0, 1, T)
    Q = np.zeros((T, n, n))
    Q[:, 0, 0] = 1.0
    Q[-1] = 10 * np.eye(n)
    return oc.control.lqt(oc.control.Integrator(2, order=2, dt=0.05), oc.Reference(mu, Q), 1e-2 * np.eye(2), np.zeros(n))


def test_policy_is_the_affine_feedback_and_checks_step_and_state():
    # issue 15 (catalogue): a NaN state returned a NaN command, a string or a (0,) state a
    # raw numpy error, t=1.5 a raw IndexError
    sol = _solution()
    x = np.array([0.1, -0.2, 0.3, 0.0])
    np.testing.assert_allclose(sol(3, x), sol.k[3] - sol.K[3] @ x, rtol=1e-14)
    np.testing.assert_allclose(sol(3, np.stack([x, 2 * x])), [sol(3, x), sol(3, 2 * x)], rtol=1e-14)
    for bad in (np.array([np.nan, 0, 0, 0]), np.array([np.inf, 0, 0, 0]), np.array([1j, 0, 0, 0]), "abc", None, np.zeros(0), np.zeros(3),
                [[1.0, 2.0], [3.0]], np.zeros((2, 2, 4))):
        with pytest.raises(InputError, match="LQT policy: x"):
            sol(3, bad)
    for t in (1.5, "3", None, True, 19, -20):
        with pytest.raises(InputError, match="LQT policy: step"):
            sol(t, x)
