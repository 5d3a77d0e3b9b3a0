import numpy as np
import pytest
import scipy.linalg

from occtrl.control import Integrator, LinearSystem
from occtrl.control.lqr import finite_horizon_lqr, lqr, lqr_continuous, solve_care, solve_dare
from occtrl.exceptions import InputError, SolverError


def random_problem(rng, n=5, m=2):
    L = rng.normal(size=(n, n))
    M = rng.normal(size=(m, m))
    return rng.normal(size=(n, n)), rng.normal(size=(n, m)), L @ L.T, M @ M.T + 0.1 * np.eye(m)


@pytest.mark.parametrize("method", ["doubling", "schur"])
def test_dare_matches_scipy(method):
    rng = np.random.default_rng(0)
    for _ in range(5):
        A, B, Q, R = random_problem(rng)  # random A: usually unstable
        P = solve_dare(A, B, Q, R, method=method)
        Ps = scipy.linalg.solve_discrete_are(A, B, Q, R)
        np.testing.assert_allclose(P, Ps, rtol=1e-9, atol=1e-9 * np.abs(Ps).max())
    s = Integrator(dim=2, order=2, dt=0.01)  # eigenvalues on the unit circle, position-only weight
    Q = np.diag([1.0, 1.0, 0.0, 0.0])
    Ps = scipy.linalg.solve_discrete_are(s.A, s.B, Q, 1e-3 * np.eye(2))
    np.testing.assert_allclose(solve_dare(s.A, s.B, Q, 1e-3, method=method), Ps, rtol=1e-9)


def test_care_matches_scipy():
    rng = np.random.default_rng(1)
    for _ in range(5):
        A, B, Q, R = random_problem(rng)
        np.testing.assert_allclose(solve_care(A, B, Q, R), scipy.linalg.solve_continuous_are(A, B, Q, R), rtol=1e-9)


def test_lqr_gain_and_stability():
    s = Integrator(dim=2, order=2, dt=0.05)
    sol = lqr(s, np.eye(4), 0.1)
    P = scipy.linalg.solve_discrete_are(s.A, s.B, np.eye(4), 0.1 * np.eye(2))
    K = np.linalg.solve(0.1 * np.eye(2) + s.B.T @ P @ s.B, s.B.T @ P @ s.A)
    np.testing.assert_allclose(sol.K, K, rtol=1e-9)
    assert np.abs(sol.eigenvalues).max() < 1 and sol.residual < 1e-10 and not sol.continuous
    np.testing.assert_allclose(sol(0, np.ones(4)), -K @ np.ones(4))


def test_finite_horizon_gains_converge_to_lqr():
    s = Integrator(dim=2, order=2, dt=0.05)
    Q, R = np.diag([1.0, 2.0, 0.1, 0.1]), 0.01
    K_inf = lqr(s, Q, R).K
    errors = [np.abs(finite_horizon_lqr(s, Q, R, T)[0][0] - K_inf).max() for T in (5, 20, 80, 400)]
    assert all(a > b for a, b in zip(errors, errors[1:]))
    assert errors[-1] < 1e-8 * np.abs(K_inf).max()
    K, P = finite_horizon_lqr(s, Q, R, 400)
    assert K.shape == (399, 2, 4) and P.shape == (400, 4, 4)
    P_inf = lqr(s, Q, R).P
    np.testing.assert_allclose(P[0], P_inf, rtol=1e-8, atol=1e-12 * np.abs(P_inf).max())


def test_continuous_lqr_is_the_small_dt_limit():
    # a discrete problem with weights Q dt, R dt on the zoh system tends to the CARE as dt -> 0
    Ac = np.kron(np.eye(2, k=1), np.eye(2))
    Bc = np.kron(np.eye(2)[:, -1:], np.eye(2))
    Q, R = np.eye(4), 0.1 * np.eye(2)
    cont = lqr_continuous(Ac, Bc, Q, R)
    assert cont.continuous and np.real(cont.eigenvalues).max() < 0
    errs = []
    for dt in (1e-1, 1e-2, 1e-3):
        d = lqr(LinearSystem.from_continuous(Ac, Bc, dt), Q * dt, R * dt)
        errs.append(np.abs(d.K - cont.K).max())
    assert errs[0] > errs[1] > errs[2] and errs[2] < 1e-2 * np.abs(cont.K).max()


def test_not_stabilizable_raises():
    A = np.diag([2.0, 0.5])
    B = np.array([[0.0], [1.0]])  # the unstable mode is not actuated
    for method in ("doubling", "schur"):
        with pytest.raises(SolverError, match="stabiliz"):
            solve_dare(A, B, np.eye(2), 1.0, method=method)
    with pytest.raises(SolverError):
        solve_care(np.diag([1.0, -1.0]), B, np.eye(2), 1.0)


def test_bad_inputs():
    s = Integrator(dim=1, order=2, dt=0.1)
    with pytest.raises(InputError, match="positive definite"):
        lqr(s, np.eye(2), 0.0)
    with pytest.raises(InputError, match="semi-definite"):
        lqr(s, -np.eye(2), 1.0)
    with pytest.raises(InputError, match="symmetric"):
        lqr(s, np.array([[1.0, 1.0], [0.0, 1.0]]), 1.0)
    with pytest.raises(InputError, match="time-invariant"):
        lqr(LinearSystem(np.ones((3, 2, 2)), np.ones((3, 2, 1))), np.eye(2), 1.0)
    with pytest.raises(InputError, match="method"):
        solve_dare(s.A, s.B, np.eye(2), 1.0, method="newton")


def test_dare_checks_stabilizability_residual_and_detectability():
    """B = 0 with an unstable A has no solution: both methods say which mode (the doubling
    iterate used to diverge to 1e87 and report residual 0)."""
    unstable = LinearSystem(np.diag([2.0, 0.5]), np.zeros((2, 1)))
    for method in ("doubling", "schur"):
        with pytest.raises(SolverError, match=r"mode 2 .*not stabilizable"):
            lqr(unstable, np.eye(2), 1.0, method=method)
    # B = 0 with a stable A is fine: P solves the Lyapunov equation P = Q + A'PA, K = 0
    A = np.array([[0.5, 0.2], [0.0, -0.3]])
    sol = lqr(LinearSystem(A, np.zeros((2, 1))), np.eye(2), 1.0)
    np.testing.assert_allclose(sol.P, scipy.linalg.solve_discrete_lyapunov(A.T, np.eye(2)), rtol=1e-12)
    assert np.abs(sol.K).max() == 0.0 and sol.residual < 1e-14
    # a marginal mode that Q does not see: no stabilizing solution, named as such
    with pytest.raises(SolverError, match="not detectable"):
        solve_dare(np.diag([1.0, 0.5]), np.array([[1.0], [0.0]]), np.diag([0.0, 1.0]), 1.0)


def test_horizon_and_magnitudes_are_checked():
    # issue 15 (catalogue): finite_horizon_lqr T=inf/10**9 gave OverflowError/MemoryError;
    # solve_care with B at 1e160 a raw "array must not contain infs" from scipy
    system = Integrator(2, order=2, dt=0.05)
    for T in (float("inf"), 10**9, None, "abc", 1):
        with pytest.raises(InputError, match="T"):
            finite_horizon_lqr(system, np.eye(4), np.eye(2), T)
    K, P = finite_horizon_lqr(system, np.eye(4), np.eye(2), 5.0)
    assert K.shape == (4, 2, 4)
    with pytest.raises(InputError, match="B: value"):
        solve_care(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1e160]]), np.eye(2), np.eye(1))
