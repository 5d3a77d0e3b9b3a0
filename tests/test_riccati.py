"""The Riccati core against independent oracles: the textbook eq. (53)-(57), a 60-digit
solution of stiff problems, scipy's DARE, and factorization identities. Both backends."""

from __future__ import annotations

import ctypes
import warnings

import mpmath
import numpy as np
import pytest
import scipy.linalg

from occtrl.control import Integrator, LinearSystem, Reference, _riccati, lqt
from occtrl.exceptions import ConvergenceWarning, InputError, SolverError

BACKENDS = ["numpy"] + (["c"] if _riccati.kernel_available() else [])


def textbook(A, B, Q, mu, R):
    """Eq. (53)-(57) as printed (value ``x'Px - 2p'x``), with explicit inverses."""
    T, n = mu.shape
    P, p = np.empty((T, n, n)), np.empty((T, n))
    K, k = np.empty((T - 1, B.shape[-1], n)), np.empty((T - 1, B.shape[-1]))
    P[-1], p[-1] = Q[-1], Q[-1] @ mu[-1]
    for t in range(T - 2, -1, -1):
        Hinv = np.linalg.inv(R + B[t].T @ P[t + 1] @ B[t])
        K[t] = Hinv @ B[t].T @ P[t + 1] @ A[t]
        k[t] = Hinv @ B[t].T @ p[t + 1]
        P[t] = Q[t] + A[t].T @ P[t + 1] @ (A[t] - B[t] @ K[t])
        p[t] = Q[t] @ mu[t] + (A[t] - B[t] @ K[t]).T @ p[t + 1]
    return P, p, K, k


def time_varying_problem(seed, T=9, n=4, m=2):
    rng = np.random.default_rng(seed)
    A = np.eye(n) + 0.2 * rng.normal(size=(T - 1, n, n))
    B = rng.normal(size=(T - 1, n, m))
    L = rng.normal(size=(T, n, 2))  # rank-2 precisions
    Q = L @ np.swapaxes(L, 1, 2)
    Q[3] = 0.0  # a free step
    mu = rng.normal(size=(T, n))
    M = rng.normal(size=(m, m))
    return A, B, Q, mu, M @ M.T + 0.5 * np.eye(m)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_riccati_is_eq_53_57(backend, seed):
    A, B, Q, mu, R = time_varying_problem(seed)
    W = _riccati.psd_factor(Q, backend=backend)
    got = _riccati.riccati(A, B, W, np.einsum("tij,tj->ti", W, mu), _riccati.control_factor(R), backend=backend)
    for name, a, b in zip("PpKk", got, textbook(A, B, Q, mu, R)):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-10 * np.abs(b).max(), err_msg=name)


@pytest.mark.parametrize("backend", BACKENDS)
def test_affine_pass_is_eq_61_on_the_augmented_state(backend):
    """Riccati on [x; 1] with eq. (59)'s precision: same policy, value equal but for the constant."""
    A, B, Q, mu, R = time_varying_problem(3)
    T, n = mu.shape
    Aa = np.zeros((T - 1, n + 1, n + 1))
    Aa[:, :n, :n], Aa[:, n, n] = A, 1.0
    Ba = np.concatenate([B, np.zeros((T - 1, 1, B.shape[-1]))], axis=1)
    Qmu = np.einsum("tij,tj->ti", Q, mu)
    Qa = np.zeros((T, n + 1, n + 1))  # eq. (59) closed form
    Qa[:, :n, :n], Qa[:, :n, n], Qa[:, n, :n] = Q, -Qmu, -Qmu
    Qa[:, n, n] = 1.0 + np.einsum("ti,ti->t", mu, Qmu)
    Pa_ref, _, Ka_ref, _ = textbook(Aa, Ba, Qa, np.zeros((T, n + 1)), R)
    W = _riccati.psd_factor(Q, backend=backend)
    from occtrl.control.lqt import augmented_factor

    Pa, pa, Ka, _ = _riccati.riccati(Aa, Ba, augmented_factor(W, np.einsum("tij,tj->ti", W, mu)), np.zeros((T, n + 1)),
                                     _riccati.control_factor(R), backend=backend, affine=True)  # fmt: skip
    np.testing.assert_allclose(Ka, Ka_ref, rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(Pa[:, :n, :], Pa_ref[:, :n, :], rtol=1e-9, atol=1e-9 * np.abs(Pa_ref).max())
    assert np.abs(pa).max() == 0.0
    # the constant is dropped: V~ = |S11 x + s12|^2 has minimum 0, so P~[n, n] = p' P^-1 p
    for t in range(T - 2):
        P, pt = Pa[t, :n, :n], -Pa[t, :n, n]
        np.testing.assert_allclose(Pa[t, n, n], pt @ np.linalg.solve(P, pt), rtol=1e-8)
    assert (Pa[:, n, n] < Pa_ref[:, n, n]).all()  # the textbook's carries the cost's constant


@pytest.mark.parametrize("backend", BACKENDS)
def test_psd_factor(backend):
    rng = np.random.default_rng(4)
    L = rng.normal(size=(5, 4, 4))
    Q = L @ np.swapaxes(L, 1, 2)
    Q[1] = 0.0
    Q[2] = np.outer(L[2, 0], L[2, 0]) + np.outer(L[2, 1], L[2, 1])  # rank 2
    Q[3] = np.diag([1e10, 1e-2, 0.0, 3.0])  # spread scales, one zero
    W = _riccati.psd_factor(Q, backend=backend)
    for t in range(5):
        np.testing.assert_allclose(W[t].T @ W[t], Q[t], rtol=1e-12, atol=1e-12 * np.abs(Q[t]).max())
    assert np.abs(W[1]).max() == 0.0
    assert np.linalg.matrix_rank(W[2]) == 2


def test_finite_horizon_matches_scipy_dare():
    """A long horizon on a time-invariant problem converges to the DARE solution (scipy)."""
    s = Integrator(dim=2, order=2, dt=0.1)
    Q = np.diag([1.0, 2.0, 0.1, 0.0])
    T = 300
    W = _riccati.psd_factor(np.broadcast_to(Q, (T, 4, 4)).copy())
    P, p, K, k = _riccati.riccati(s.A, s.B, W, np.zeros((T, 4)), _riccati.control_factor(1e-2 * np.eye(2)))
    Ps = scipy.linalg.solve_discrete_are(s.A, s.B, Q, 1e-2 * np.eye(2))
    np.testing.assert_allclose(P[0], Ps, rtol=1e-9, atol=1e-12 * np.abs(Ps).max())
    K_inf = np.linalg.solve(1e-2 * np.eye(2) + s.B.T @ Ps @ s.B, s.B.T @ Ps @ s.A)
    np.testing.assert_allclose(K[0], K_inf, rtol=1e-9, atol=1e-12 * np.abs(K_inf).max())
    assert np.abs(p).max() == 0.0 and np.abs(k).max() == 0.0


@pytest.mark.parametrize("backend", BACKENDS)
def test_singular_h_is_reported(backend):
    A, B = np.eye(2), np.zeros((2, 1))  # B = 0 and R = 0: H = 0
    W = _riccati.psd_factor(np.broadcast_to(np.eye(2), (4, 2, 2)).copy())
    with pytest.raises(InputError, match="numerically singular at step 2"):
        _riccati.riccati(A, B, W, np.zeros((4, 2)), np.zeros((1, 1)), backend=backend)


@pytest.mark.parametrize("backend", BACKENDS)
def test_rollout_is_the_closed_loop(backend):
    A, B, Q, mu, R = time_varying_problem(5)
    rng = np.random.default_rng(5)
    K, k, x0 = rng.normal(size=(8, 2, 4)), rng.normal(size=(8, 2)), rng.normal(size=4)
    x, u = _riccati.rollout(A, B, K, k, x0, backend=backend)
    np.testing.assert_allclose(u, k - np.einsum("tij,tj->ti", K, x[:-1]), atol=1e-12)
    np.testing.assert_allclose(x, LinearSystem(A, B).simulate(x0, u), atol=1e-12)


# ---------------------------------------------------------------------------- stiff problems
def oracle_controls(system, ref, R, x0, digits=50):
    """Optimal controls of eq. (47) to ``digits`` digits: normal equations of eq. (49)-(50)
    in mpmath (exact inputs, so its answer is the true one to the printed precision)."""
    mpmath.mp.dps = digits
    T, n, m = ref.T, system.n, system.m
    A, B = system.A, system.B
    mA, mB = mpmath.matrix(A.tolist()), mpmath.matrix(B.tolist())
    G = [mB]  # A^d B
    for _ in range(T - 2):
        G.append(mA * G[-1])
    Apow = [mpmath.eye(n)]
    for _ in range(T - 1):
        Apow.append(mA * Apow[-1])
    N = (T - 1) * m
    H, g = mpmath.zeros(N, N), mpmath.zeros(N, 1)
    x0m = mpmath.matrix(x0.tolist())
    for t in range(1, T):
        S = mpmath.zeros(n, N)
        for s in range(t):
            S[:, s * m : (s + 1) * m] = G[t - 1 - s]
        Qt = mpmath.matrix(ref.Q[t].tolist())
        QS = Qt * S
        H += S.T * QS
        g += QS.T * (mpmath.matrix(ref.mu[t].tolist()) - Apow[t] * x0m)
    Rm = mpmath.matrix(np.broadcast_to(R, (m, m)).tolist())
    for s in range(T - 1):
        H[s * m : (s + 1) * m, s * m : (s + 1) * m] += Rm
    u = mpmath.lu_solve(H, g)
    return np.array([float(v) for v in u]).reshape(T - 1, m)


def stiff_cases():
    s = Integrator(dim=2, order=2, dt=0.5)
    rng = np.random.default_rng(7)
    cases = []
    for q, r in ((1e10, 1e-8), (1e14, 1e-20), (1e6, 1e-8)):  # the case first
        ref = Reference.via_points(12, {3: ([1.0, 2.0], q), 7: ([0.0, 1.0], q), -1: ([3.0, -1.0], q)}).embed(4, [0, 1])
        cases.append((f"via q={q:g} R={r:g}", s, ref, r * np.eye(2), np.zeros(4)))
    L = rng.normal(size=(12, 4, 4))
    Q = 10 ** rng.uniform(0, 10, size=(12, 1, 1)) * (L @ np.swapaxes(L, 1, 2))
    cases.append(("full Q up to 1e10, R=1e-8", s, Reference(rng.normal(size=(12, 4)), Q), 1e-8 * np.eye(2), rng.normal(size=4)))
    cases.append(("R=1e6 over Q~1e-4", s, Reference(rng.normal(size=(12, 4)), 1e-4 * (L @ np.swapaxes(L, 1, 2))), 1e6 * np.eye(2), rng.normal(size=4)))
    return cases


@pytest.mark.parametrize("case", stiff_cases(), ids=lambda c: c[0])
def test_stiff_problems_match_a_60_digit_solution(case):
    """R = 1e-8 .. 1e-20 against Q up to 1e14, dt = 0.5: every method and backend gives the
    commands of the high-precision solution, silently (issue 15 item 14)."""
    name, system, ref, R, x0 = case
    u_true = oracle_controls(system, ref, R, x0)
    scale = np.abs(u_true).max()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sols = [lqt(system, ref, R, x0, method=me) for me in ("recursive", "batch", "augmented")]
        sols += [lqt(system, ref, R, x0, method=me, backend="numpy") for me in ("recursive", "augmented")]
    for s in sols:
        assert np.abs(s.u - u_true).max() < 1e-10 * scale, (s.method, s.backend)
    if name.startswith("via q=1e+10"):  # the case is stiff: the textbook form fails on it
        P, p, K, k = textbook(*system.matrices(ref.T), ref.Q, ref.mu, R)
        x, u = _riccati.rollout(system.A, system.B, K, k, x0, backend="numpy")
        assert np.abs(u - u_true).max() > 1e-3 * scale


def test_hopeless_batch_is_reported_not_returned_silently():
    s = Integrator(dim=2, order=3, dt=0.5)
    ref = Reference.via_points(30, {5: ([1.0, 2.0], 1e100), 12: ([0, 1.0], 1e100), -1: ([3.0, -1.0], 1e100)}).embed(6, [0, 1])
    with pytest.warns(ConvergenceWarning, match="ill-conditioned"):
        lqt(s, ref, 1e-200, np.zeros(6), method="batch")
    tiny = Integrator(dim=2, order=3, dt=1e-3)
    ref = Reference.via_points(30, {5: ([1.0, 2.0], 1.0), 12: ([0, 1.0], 1.0), -1: ([3.0, -1.0], 1.0)}).embed(6, [0, 1])
    with pytest.raises(SolverError, match="overflowed"):
        lqt(tiny, ref, 1e-300, np.zeros(6), method="batch")
    sol = lqt(tiny, ref, 1e-300, np.zeros(6))  # the square-root recursion still hits the via points
    np.testing.assert_allclose(sol.x[[5, 12, -1], :2], [[1.0, 2.0], [0.0, 1.0], [3.0, -1.0]], atol=1e-9)


class _WrongBuild:
    """The compiled library with one output perturbed after the real call: a wrong or stale
    build that the self-test must reject before it is kept."""

    def __init__(self, lib, fault):
        self.lib, self.fault = lib, fault

    @staticmethod
    def _nudge(address, size):
        out = np.ctypeslib.as_array((ctypes.c_double * size).from_address(address))
        out[-1] += 1e-6 * (1.0 + abs(out[-1]))

    def occtrl_psd_factor(self, T, n, Q, W, work):
        self.lib.occtrl_psd_factor(T, n, Q, W, work)
        if self.fault == "factor":
            self._nudge(W, T * n * n)

    def occtrl_riccati(self, T, n, m, *args):
        status = self.lib.occtrl_riccati(T, n, m, *args)
        affine, (P, p, K, k) = args[8], args[9:13]
        if self.fault == "gain":
            self._nudge(K, (T - 1) * m * n)
        if self.fault == "feedforward_affine" and affine:
            self._nudge(k, (T - 1) * m)
        if self.fault == "value":
            self._nudge(P, T * n * n)
            self._nudge(p, T * n)
        return status

    def occtrl_rollout(self, T, n, m, *args):
        self.lib.occtrl_rollout(T, n, m, *args)
        if self.fault == "rollout":
            self._nudge(args[-2], T * n)


@pytest.mark.skipif("c" not in BACKENDS, reason="no C compiler")
def test_self_test_keeps_the_build_and_rejects_wrong_ones():
    lib = _riccati._lib()
    assert _riccati._self_test(lib)
    for fault in ("factor", "gain", "feedforward_affine", "value", "rollout"):
        assert not _riccati._self_test(_WrongBuild(lib, fault)), fault


def test_rollout_batch_default_backend_and_constant_system():
    # a batch of starts equals one rollout per start; the default backend and a constant
    # (A, B) give the closed loop of the same gains
    A, B, Q, mu, R = time_varying_problem(6)
    rng = np.random.default_rng(6)
    K, k, X0 = rng.normal(size=(8, 2, 4)), rng.normal(size=(8, 2)), rng.normal(size=(3, 4))
    xs, us = _riccati.rollout(A, B, K, k, X0)
    assert xs.shape == (3, 9, 4) and us.shape == (3, 8, 2)
    for j in range(3):
        x, u = _riccati.rollout(A, B, K, k, X0[j])
        np.testing.assert_allclose(xs[j], x, atol=1e-12)
        np.testing.assert_allclose(us[j], u, atol=1e-12)
        np.testing.assert_allclose(u, k - np.einsum("tij,tj->ti", K, x[:-1]), atol=1e-12)
    x, u = _riccati.rollout(A[0], B[0], K, k, X0[0])
    np.testing.assert_allclose(x, LinearSystem(np.broadcast_to(A[0], A.shape), np.broadcast_to(B[0], B.shape)).simulate(X0[0], u), atol=1e-12)


@pytest.mark.skipif("c" not in BACKENDS, reason="no C compiler")
def test_declared_signatures_carry_the_calls():
    # declaring the library again (as the loader does) leaves every entry point callable
    lib = _riccati._lib()
    _riccati._declare(lib)
    assert _riccati.kernel_available()
    A, B, Q, mu, R = time_varying_problem(7)
    W = _riccati.psd_factor(Q, backend="c")
    np.testing.assert_allclose(np.swapaxes(W, 1, 2) @ W, Q, atol=1e-12)
    args = (A, B, W, np.einsum("tij,tj->ti", W, mu), _riccati.control_factor(R))
    for got, ref in zip(_riccati.riccati(*args, backend="c"), _riccati.riccati(*args, backend="numpy")):
        np.testing.assert_allclose(got, ref, rtol=1e-10, atol=1e-10)
    K, k = _riccati.riccati(*args, backend="c")[2:]
    for got, ref in zip(_riccati.rollout(A, B, K, k, np.ones(4), backend="c"), _riccati.rollout(A, B, K, k, np.ones(4), backend="numpy")):
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_stepwise_control_weights_and_their_factors(backend):
    # R_t per step: the factors are upper triangular with U_t' U_t = R_t, and the pass equals
    # the textbook eq. (53)-(57) with R_t in place of R
    A, B, Q, mu, R = time_varying_problem(8)
    rng = np.random.default_rng(8)
    L = rng.normal(size=(8, 2, 2))
    Rs = L @ np.swapaxes(L, 1, 2) + 0.3 * np.eye(2)
    U = _riccati.control_factor(Rs)
    np.testing.assert_array_equal(np.tril(U, -1), 0.0)
    np.testing.assert_allclose(np.swapaxes(U, 1, 2) @ U, Rs, rtol=1e-13)
    W = _riccati.psd_factor(Q, backend=backend)
    got = _riccati.riccati(A, B, W, np.einsum("tij,tj->ti", W, mu), U, backend=backend)
    T, n = mu.shape
    P, p = np.empty((T, n, n)), np.empty((T, n))
    K, k = np.empty((T - 1, 2, n)), np.empty((T - 1, 2))
    P[-1], p[-1] = Q[-1], Q[-1] @ mu[-1]
    for t in range(T - 2, -1, -1):
        Hinv = np.linalg.inv(Rs[t] + B[t].T @ P[t + 1] @ B[t])
        K[t], k[t] = Hinv @ B[t].T @ P[t + 1] @ A[t], Hinv @ B[t].T @ p[t + 1]
        P[t] = Q[t] + A[t].T @ P[t + 1] @ (A[t] - B[t] @ K[t])
        p[t] = Q[t] @ mu[t] + (A[t] - B[t] @ K[t]).T @ p[t + 1]
    for name, a, b in zip("PpKk", got, (P, p, K, k)):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-10 * np.abs(b).max(), err_msg=name)


@pytest.mark.parametrize("backend", BACKENDS)
def test_psd_factor_drops_rounding_per_step(backend):
    # the rank threshold is relative to each step's largest eigenvalue: a 1e-6 eigenvalue
    # next to a step of scale 1e10 is kept
    Q = np.stack([np.diag([1e10, 1.0, 2.0]), np.diag([1.0, 1e-6, 2.0]), np.zeros((3, 3))])
    W = _riccati.psd_factor(Q, backend=backend)
    for t in range(3):
        np.testing.assert_allclose(W[t].T @ W[t], Q[t], rtol=1e-12, atol=1e-13 * max(1.0, np.abs(Q[t]).max()))


def test_numpy_backend_never_enters_the_kernel(monkeypatch):
    def no_c(*args, **kwargs):
        raise AssertionError("the C kernel was called with backend='numpy'")

    for name in ("_psd_factor_c", "_riccati_c", "_rollout_c"):
        monkeypatch.setattr(_riccati, name, no_c)
    A, B, Q, mu, R = time_varying_problem(9)
    W = _riccati.psd_factor(Q, backend="numpy")
    P, p, K, k = _riccati.riccati(A, B, W, np.einsum("tij,tj->ti", W, mu), _riccati.control_factor(R), backend="numpy")
    x, u = _riccati.rollout(A, B, K, k, np.ones(4), backend="numpy")
    assert np.isfinite(x).all() and np.isfinite(P).all()
