"""Linear quadratic regulation (LQR): finite and infinite horizon, discrete and continuous.

The infinite-horizon limit of the Riccati recursion (eq. 53, 61) with constant ``Q``, ``R``
is the discrete algebraic Riccati equation (DARE)::

    P = Q + A' P A - A' P B (R + B' P B)^{-1} B' P A,      K = (R + B' P B)^{-1} B' P A

and for ``dx/dt = A x + B u`` the continuous one (CARE, chapter section 4.1 "a similar
approach ... in a continuous form")::

    A' P + P A - P B R^{-1} B' P + Q = 0,                  K = R^{-1} B' P

with the policy ``u = -K x`` in both cases. The DARE is solved by the structure-preserving
doubling algorithm (quadratic convergence, only n x n solves; Chu, Fan & Lin 2005) or by
the ordered QZ decomposition of the symplectic pencil; the CARE by the ordered Schur
decomposition of the Hamiltonian matrix (Laub 1979).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from .._validation import as_array, check_count, check_magnitude, finite_array
from ..exceptions import InputError, SolverError
from . import _riccati
from .lqt import control_weights
from .system import LinearSystem, compact_matrices


@dataclass(frozen=True)
class LQRSolution:
    """An LQR controller ``u = -K x``, called as every controller: ``u = sol(t, x)``.

    Attributes:
        K: gain (m, n).
        P: solution of the algebraic Riccati equation (n, n) (cost-to-go ``x' P x``).
        eigenvalues: closed-loop eigenvalues of ``A - B K`` (n,), inside the unit circle
            (discrete) or in the left half-plane (continuous).
        continuous: True for the CARE solution.
        residual: relative residual of the Riccati equation at ``P``.
    """

    K: np.ndarray
    P: np.ndarray
    eigenvalues: np.ndarray
    continuous: bool
    residual: float

    def __post_init__(self) -> None:
        for a in (self.K, self.P, self.eigenvalues):
            a.setflags(write=False)

    def __call__(self, t: int, x: np.ndarray) -> np.ndarray:
        """Control ``-K x`` for a state (n,) or states (N, n); ``t`` is ignored (time-invariant)."""
        return -np.asarray(x, float) @ self.K.T


def _check_qr(A: Any, B: Any, Q: Any, R: Any) -> tuple[np.ndarray, ...]:
    A = finite_array(A, "A", ndim=2)
    B = finite_array(B, "B", ndim=2)
    check_magnitude(A, "A")
    check_magnitude(B, "B")  # (B R^-1 B' is formed)
    n, m = B.shape
    if A.shape != (n, n):
        raise InputError(f"A: expected ({n}, {n}) to match B {B.shape}, got {A.shape}")
    Q = finite_array(Q, "Q")
    Q = Q * np.eye(n) if Q.ndim == 0 else Q
    if Q.shape != (n, n):
        raise InputError(f"Q: expected a scalar or ({n}, {n}), got {Q.shape}")
    if np.abs(Q - Q.T).max() > 1e-10 * max(1.0, np.abs(Q).max()):
        raise InputError("Q is not symmetric")
    Q = 0.5 * (Q + Q.T)
    if np.linalg.eigvalsh(Q).min() < -1e-10 * max(1.0, np.abs(Q).max()):
        raise InputError("Q is not positive semi-definite")
    R = as_array(R, "R")
    if R.ndim > 2:
        raise InputError(f"R: expected a scalar or ({m}, {m}) for an infinite horizon, got {R.shape}")
    return A, B, Q, control_weights(R, m, 2)


def _dare_residual(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, P: np.ndarray) -> float:
    """Largest entry of the DARE residual relative to the largest of its terms (a backward
    error: 1e-16 is exact; a divergent iterate does not look converged relative to itself)."""
    PB = P @ B
    APA = A.T @ P @ A
    corr = A.T @ PB @ np.linalg.solve(R + B.T @ PB, PB.T @ A)
    res = Q + APA - corr - P
    scale = max(np.abs(Q).max(), np.abs(APA).max(), np.abs(corr).max(), np.abs(P).max(), np.finfo(float).tiny)
    return float(np.abs(res).max() / scale)


def _dare_failure_hint(A: np.ndarray, B: np.ndarray, Q: np.ndarray) -> str:
    """Which condition fails, by the PBH test on the modes that matter."""
    n = A.shape[0]
    for lam in np.linalg.eigvals(A):
        M = A - lam * np.eye(n)
        scale = max(1.0, np.abs(A).max())
        if abs(lam) >= 1 - 1e-9 and np.linalg.svd(np.hstack([M, B]), compute_uv=False)[-1] < 1e-10 * scale:
            return f"the mode {lam:.4g} (|lambda| >= 1) of A is not reachable through B: (A, B) is not stabilizable"
        if abs(abs(lam) - 1) < 1e-9 and np.linalg.svd(np.vstack([M, Q]), compute_uv=False)[-1] < 1e-10 * scale:
            return f"the mode {lam:.4g} on the unit circle is not seen by Q: (A, Q) is not detectable"
    return "no stabilizing solution found (is (A, B) stabilizable and (A, Q) detectable?)"


def _check_dare(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, P: np.ndarray, method: str) -> tuple[np.ndarray, float]:
    """Gain and residual of a DARE solution; raises unless it solves the DARE and stabilizes."""
    if not np.isfinite(P).all():
        raise SolverError(f"solve_dare ({method}): {_dare_failure_hint(A, B, Q)}")
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    rho = float(np.abs(np.linalg.eigvals(A - B @ K)).max())
    res = _dare_residual(A, B, Q, R, P)
    if not rho < 1.0 or res > 1e-8:
        what = f"closed-loop spectral radius {rho:.6g}, relative residual {res:.1e}"
        raise SolverError(f"solve_dare ({method}): {_dare_failure_hint(A, B, Q)} ({what})")
    return K, res


def solve_dare(
    A: Any, B: Any, Q: Any, R: Any, method: str = "doubling", tol: float = 1e-13, max_iter: int = 100
) -> np.ndarray:
    """Stabilizing solution of the discrete algebraic Riccati equation.

    Args:
        A: (n, n); B: (n, m); Q: (n, n) symmetric PSD or scalar; R: (m, m) PD or scalar.
        method: ``"doubling"`` (structure-preserving doubling) or ``"schur"`` (ordered QZ of
            the symplectic pencil).
        tol: relative change of the doubling iterate at which to stop.
        max_iter: doubling iterations (each doubles the horizon: 60 is ~1e18 steps).

    Returns:
        P (n, n), symmetric PSD.

    Raises:
        SolverError: unless ``P`` is finite, solves the DARE (relative residual <= 1e-8)
            and stabilizes (closed-loop spectral radius < 1); the message names the mode
            that is not stabilizable or not detectable (PBH test).
    """
    A, B, Q, R = _check_qr(A, B, Q, R)
    n = A.shape[0]
    G = B @ np.linalg.solve(R, B.T)
    G = 0.5 * (G + G.T)
    if method == "doubling":
        Ak, Gk, Hk = A, G, Q
        eye = np.eye(n)
        with np.errstate(over="ignore", invalid="ignore"):  # divergence is detected below
            for _ in range(max_iter):
                W = eye + Gk @ Hk
                try:
                    WA = np.linalg.solve(W, Ak)  # (I + G H)^{-1} A
                    WG = np.linalg.solve(W, Gk)  # (I + G H)^{-1} G
                except np.linalg.LinAlgError:
                    Hk = np.full((n, n), np.nan)
                    break
                Hn = Hk + Ak.T @ Hk @ WA
                Gk = Gk + Ak @ WG @ Ak.T
                Ak = Ak @ WA
                Hn, Gk = 0.5 * (Hn + Hn.T), 0.5 * (Gk + Gk.T)
                done = np.abs(Hn - Hk).max() <= tol * max(1.0, np.abs(Hn).max())
                Hk = Hn
                if done or not np.isfinite(Hk).all():
                    break
        P = Hk
    elif method == "schur":
        # symplectic pencil  [[A, 0], [-Q, I]] z = lambda [[I, G], [0, A']] z
        Z = np.zeros((n, n))
        L = np.block([[A, Z], [-Q, np.eye(n)]])
        M = np.block([[np.eye(n), G], [Z, A.T]])
        U = scipy.linalg.ordqz(L, M, sort="iuc", output="real")[-1]  # stable deflating subspace first
        U11, U21 = U[:n, :n], U[n:, :n]
        try:
            P = np.linalg.solve(U11.T, U21.T).T
        except np.linalg.LinAlgError:
            P = np.full((n, n), np.nan)
        P = 0.5 * (P + P.T)
    else:
        raise InputError(f"method must be 'doubling' or 'schur', got {method!r}")
    _check_dare(A, B, Q, R, P, method)
    return P


def solve_care(A: Any, B: Any, Q: Any, R: Any) -> np.ndarray:
    """Stabilizing solution of ``A' P + P A - P B R^{-1} B' P + Q = 0`` (ordered Hamiltonian Schur).

    Args:
        A: (n, n); B: (n, m); Q: (n, n) PSD or scalar; R: (m, m) PD or scalar.

    Returns:
        P (n, n).
    """
    A, B, Q, R = _check_qr(A, B, Q, R)
    n = A.shape[0]
    G = B @ np.linalg.solve(R, B.T)
    H = np.block([[A, -G], [-Q, -A.T]])
    _, U, sdim = scipy.linalg.schur(H, output="real", sort="lhp")
    if sdim != n:
        raise SolverError(f"solve_care: {sdim} stable Hamiltonian eigenvalues, expected {n} (not stabilizable?)")
    try:
        P = np.linalg.solve(U[:n, :n].T, U[n:, :n].T).T
    except np.linalg.LinAlgError:
        raise SolverError("solve_care: singular stable subspace basis (not stabilizable or not detectable?)") from None
    P = 0.5 * (P + P.T)
    res = A.T @ P + P @ A - P @ G @ P + Q
    if not np.isfinite(P).all() or np.abs(res).max() > 1e-8 * max(1.0, np.abs(P).max()):
        raise SolverError("solve_care: the Schur solution does not satisfy the CARE (ill-conditioned problem)")
    return P


def lqr(system: LinearSystem, Q: Any, R: Any, method: str = "doubling") -> LQRSolution:
    """Infinite-horizon discrete LQR of a time-invariant system.

    Args:
        system: a time-invariant :class:`LinearSystem` (e.g. :class:`Integrator`).
        Q: state weight (n, n) or scalar; R: control weight (m, m) or scalar.
        method: DARE solver, see :func:`solve_dare`.
    """
    if not isinstance(system, LinearSystem) or system.time_varying:
        raise InputError("lqr: expected a time-invariant LinearSystem")
    A, B = system.A, system.B
    P = solve_dare(A, B, Q, R, method=method)
    _, _, Qm, Rm = _check_qr(A, B, Q, R)
    K, res = _check_dare(A, B, Qm, Rm, P, method)
    return LQRSolution(K, P, np.linalg.eigvals(A - B @ K), False, res)


def lqr_continuous(A: Any, B: Any, Q: Any, R: Any) -> LQRSolution:
    """Infinite-horizon continuous LQR of ``dx/dt = A x + B u``; ``u = -R^{-1} B' P x``."""
    A, B, Qm, Rm = _check_qr(A, B, Q, R)
    P = solve_care(A, B, Qm, Rm)
    K = np.linalg.solve(Rm, B.T @ P)
    res = A.T @ P + P @ A - P @ B @ K + Qm
    return LQRSolution(K, P, np.linalg.eigvals(A - B @ K), True, float(np.abs(res).max() / max(1.0, np.abs(P).max())))


def finite_horizon_lqr(
    system: LinearSystem, Q: Any, R: Any, T: int, Qf: Any = None
) -> tuple[np.ndarray, np.ndarray]:
    """Time-varying LQR gains of the horizon-T regulation problem (eq. 53, 56 with zero target).

    Args:
        system: a :class:`LinearSystem`, constant or time-varying.
        Q: state weight (n, n) or scalar for every step; Qf: final weight (default Q).
        R: control weight, scalar, (m, m) or (T-1, m, m).
        T: horizon in steps (>= 2).

    Returns:
        gains K (T-1, m, n) (``u_t = -K_t x_t``) and value matrices P (T, n, n). As T grows,
        ``K_0`` converges to :func:`lqr`'s gain.
    """
    T = check_count(T, "finite_horizon_lqr: T (steps)", minimum=2, maximum=10**6)
    n, m = system.n, system.m
    _, _, Qm, _ = _check_qr(np.eye(n), np.zeros((n, m)), Q, 1.0)
    Qs = np.broadcast_to(Qm, (T, n, n)).copy()
    if Qf is not None:
        Qs[-1] = _check_qr(np.eye(n), np.zeros((n, m)), Qf, 1.0)[2]
    Rw = control_weights(R, m, T)
    A, B = compact_matrices(system, T)
    P, _, K, _ = _riccati.riccati(A, B, _riccati.psd_factor(Qs), np.zeros((T, n)), _riccati.control_factor(Rw))
    return K, P
