"""Inverse LQT from the optimality conditions of the demonstrations (method b of :mod:`occtrl.control.ioc`).

The demonstrations must satisfy the optimality conditions of the LQT cost (eq. 47)::

    R u_t = B_t' lambda_{t+1},      lambda_t = A_t' lambda_{t+1} - Q_t (x_t - mu_t),   lambda_T = 0

The costates are linear in the weights, so the stacked residual ``r = Phi theta`` is linear in
``theta = (Q_s, R)`` (and in ``q_s = Q_s mu_s`` when the targets are estimated too).
``min |Phi theta|^2`` with the scale fixed by ``trace(R) = m``, ``diag(Q) >= 0``: an
equality-constrained least squares (exact on noiseless demos), a small QP when bounds become
active, then a projection onto the PSD cone for full matrices (no SDP needed).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import as_array
from ..exceptions import InputError, SolverError
from ._ioc_basis import diag_mask, psd_projection, sym_basis
from ._ioc_inputs import check_demos, prepare
from .ioc_result import IOCResult
from .system import LinearSystem


def demo_controls(system: LinearSystem, X: np.ndarray) -> tuple[np.ndarray, float]:
    """Controls that explain state demonstrations, ``u_t = B_t^+ (x_{t+1} - A_t x_t)``.

    Args:
        system: the :class:`LinearSystem`.
        X: demonstrations (M, T, n).

    Returns:
        controls (M, T-1, m) and the relative dynamics residual (0 for demos that follow
        the system exactly).
    """
    M, T, n = X.shape
    A, B = system.matrices(T)
    d = X[:, 1:] - np.einsum("tij,mtj->mti", A, X[:, :-1])
    U = np.einsum("tij,mtj->mti", np.linalg.pinv(B), d)
    res = d - np.einsum("tij,mtj->mti", B, U)
    return U, float(np.linalg.norm(res) / max(np.linalg.norm(d), 1e-300))


def kkt_residual(
    system: LinearSystem, X: Any, Q_t: np.ndarray, mu: np.ndarray, R: np.ndarray, U: Any = None
) -> float:
    """Relative residual ``|R u - B' lambda| / |R u|`` of the LQT optimality conditions.

    Args:
        system: the system.
        X: demonstrations (M, T, n) (or a list of (T, n)).
        Q_t: precisions (T, n, n); mu: targets (T, n); R: control weight (m, m).
        U: the demos' controls (M, T-1, m); recovered from the dynamics when None.
    """
    X = check_demos(X, system.n)
    M, T, n = X.shape
    U = demo_controls(system, X)[0] if U is None else as_array(U, "U", ndim=3)
    A, B = system.matrices(T)
    lam = np.zeros((M, n))
    r = np.empty((M, T - 1, system.m))
    for t in range(T - 1, 0, -1):  # lambda_t = A_t' lambda_{t+1} - Q_t (x_t - mu_t), lambda_T = 0
        g = np.einsum("ij,mj->mi", Q_t[t], X[:, t] - mu[t])
        lam = (lam @ A[t] if t < T - 1 else 0.0) - g
        r[:, t - 1] = U[:, t - 1] @ R.T - lam @ B[t - 1]
    Ru = np.einsum("ij,mtj->mti", R, U)
    return float(np.linalg.norm(r) / max(np.linalg.norm(Ru), 1e-300))


def ioc_kkt(
    system: LinearSystem,
    X: Any,
    mu: Any = None,
    segments: Any = None,
    U: Any = None,
    Q_form: str = "diag",
    R_form: str = "scalar",
) -> IOCResult:
    """Inverse LQT by the least-squares residual of the optimality conditions (method b).

    Args:
        system: the :class:`LinearSystem` that produced the demos.
        X: state demonstrations (M, T, n), a list of (T, n) arrays, or one (T, n).
        mu: targets (T, n) or (n,) or a :class:`Reference` (its ``mu``); None to estimate one
            constant target per segment (through the linear term ``q_s = Q_s mu_s``).
        segments: segment label per step (T,) (e.g. ``reference.states``), -1 for free
            steps; default: one segment.
        U: the demos' controls (M, T-1, m); default ``B^+ (x_{t+1} - A x_t)``.
        Q_form: ``"diag"`` or ``"full"`` precision per segment.
        R_form: ``"scalar"``, ``"diag"`` or ``"full"`` control weight.

    Returns:
        :class:`IOCResult` with ``trace(R) = m``; ``residual`` is the relative KKT residual.
    """
    if not isinstance(system, LinearSystem):
        raise InputError(f"system: expected an occtrl LinearSystem, got {type(system).__name__}")
    X, seg, mu_arr = prepare(system, X, mu, segments)
    U, dyn_res = _checked_controls(system, X, U)
    n, m = X.shape[2], system.m
    S = int(seg.max()) + 1
    EQ = sym_basis(n, Q_form)
    ER = sym_basis(m, R_form)
    est_mu = mu_arr is None
    nparam_q = S * EQ.shape[0] + (S * n if est_mu else 0)  # theta = (Q_s, [q_s], R)
    Phi = _residual_matrix(system, X, U, mu_arr, seg, EQ, ER)
    # Normalization trace(R) = m, lower bounds on diagonal entries.
    c = np.zeros(nparam_q + ER.shape[0])
    c[nparam_q:] = np.trace(ER, axis1=1, axis2=2)
    lb = np.full(nparam_q + ER.shape[0], -np.inf)
    lb[: S * EQ.shape[0]][np.tile(diag_mask(n, Q_form), S)] = 0.0
    lb[nparam_q:][diag_mask(m, R_form)] = 0.0
    theta, status = _constrained_lsq(Phi, c, float(m), lb)
    Qs, Rm, projected = _weights(theta, EQ, ER, S, nparam_q)
    if est_mu:
        mu_arr = _segment_targets(theta[S * EQ.shape[0] : nparam_q].reshape(S, n), Qs, seg)
    resid = float(np.linalg.norm(Phi @ theta) / max(np.linalg.norm(Phi[:, nparam_q:] @ theta[nparam_q:]), 1e-300))
    res = IOCResult(Qs, Rm, mu_arr, seg, resid, float("nan"), "kkt",
                    {"status": status, "projected": projected, "dynamics_residual": dyn_res})  # fmt: skip
    res.kkt_residual = kkt_residual(system, X, res.Q_t, mu_arr, Rm, U)
    return res


def _checked_controls(system: LinearSystem, X: np.ndarray, U: Any) -> tuple[np.ndarray, float]:
    """The demos' controls (M, T-1, m), given or from :func:`demo_controls`, and the dynamics
    residual of the recovered ones (``nan`` when given)."""
    M, T, _ = X.shape
    if U is None:
        return demo_controls(system, X)
    U = as_array(U, "U", ndim=3)
    if U.shape != (M, T - 1, system.m):
        raise InputError(f"U: expected {(M, T - 1, system.m)}, got {U.shape}")
    return U, float("nan")


def _residual_matrix(
    system: LinearSystem, X: np.ndarray, U: np.ndarray, mu: np.ndarray | None, seg: np.ndarray, EQ: np.ndarray,
    ER: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """``Phi`` (M (T-1) m, P) of the stacked residuals ``R u_{t-1} - B' lambda_t = Phi theta``.

    ``theta`` holds the basis coefficients of every ``Q_s`` (S nq), then, when ``mu`` is None,
    the linear terms ``q_s = Q_s mu_s`` (S n), then those of ``R`` (nr).
    """
    M, T, n = X.shape
    S = int(seg.max()) + 1
    nq = EQ.shape[0]
    est_mu = mu is None
    A, B = system.matrices(T)
    # Per-parameter contribution g_t to "Q_t (x_t - mu_t)" (the costate forcing), (P, M, T, n).
    nparam_q = S * nq + (S * n if est_mu else 0)
    G = np.zeros((nparam_q, M, T, n))
    E = X if est_mu else X - mu
    for s in range(S):
        on = seg == s
        G[s * nq : (s + 1) * nq, :, on] = np.einsum("pij,mtj->pmti", EQ, E[:, on])
        if est_mu:  # -q_s: unit vectors, the same for every demo
            for i in range(n):
                G[S * nq + s * n + i, :, on, i] = -1.0
    # Costates: lambda_t = A_t' lambda_{t+1} - g_t (row form: lambda_t = lambda_{t+1} A_t - g_t).
    lam = np.zeros((nparam_q, M, n))
    Phi_q = np.empty((nparam_q, M, T - 1, system.m))
    for t in range(T - 1, 0, -1):
        lam = (lam @ A[t] if t < T - 1 else 0.0) - G[:, :, t]
        Phi_q[:, :, t - 1] = -lam @ B[t - 1]  # residual R u_{t-1} - B' lambda_t
    Phi_r = np.einsum("pij,mtj->pmti", ER, U)
    return np.concatenate([Phi_q, Phi_r]).reshape(nparam_q + ER.shape[0], -1).T


def _weights(
    theta: np.ndarray, EQ: np.ndarray, ER: np.ndarray, S: int, nparam_q: int
) -> tuple[np.ndarray, np.ndarray, bool]:
    """Precisions (S, n, n) and control weight (m, m) of the coefficients ``theta``, projected
    onto the PSD cone, and whether a projection changed them."""
    nq = EQ.shape[0]
    m = ER.shape[-1]
    Qs = np.einsum("sp,pij->sij", theta[: S * nq].reshape(S, nq), EQ)
    Rm = np.einsum("p,pij->ij", theta[nparam_q:], ER)
    projected = False
    for s in range(S):
        Qs[s], pq = psd_projection(Qs[s])
        projected |= pq
    Rm, pr = psd_projection(Rm, floor=1e-12 * m)
    projected |= pr
    return Qs, Rm, projected


def _segment_targets(q: np.ndarray, Qs: np.ndarray, seg: np.ndarray) -> np.ndarray:
    """Targets (T, n) from the linear terms ``q_s = Q_s mu_s`` (S, n), zero on free steps."""
    S, n = q.shape
    mus = np.stack([np.linalg.lstsq(Qs[s], q[s], rcond=1e-10)[0] for s in range(S)])
    mu = np.zeros((seg.size, n))
    mu[seg >= 0] = mus[seg[seg >= 0]]
    return mu


def _constrained_lsq(Phi: np.ndarray, c: np.ndarray, rhs: float, lb: np.ndarray) -> tuple[np.ndarray, str]:
    """``min |Phi theta|^2  s.t.  c' theta = rhs, theta >= lb`` (columns scaled first)."""
    scale = np.linalg.norm(Phi, axis=0)
    scale[scale == 0] = 1.0
    Ps = Phi / scale
    cs = c / scale
    # Exact equality-constrained least squares in the null space of c'.
    i0 = int(np.argmax(np.abs(cs)))
    p = np.zeros_like(cs)
    p[i0] = rhs / cs[i0]
    Nb = np.linalg.svd(cs[None])[2][1:].T  # orthonormal null-space basis of c'
    z = np.linalg.lstsq(Ps @ Nb, -Ps @ p, rcond=None)[0]
    theta_s = p + Nb @ z
    lbs = lb / scale
    if np.all(theta_s >= lbs - 1e-9 * np.abs(theta_s).max()):
        return theta_s / scale, "least squares"
    import daqp  # bounds are active: a small convex QP, solved exactly by an active-set method

    H = np.ascontiguousarray(Ps.T @ Ps)
    big = 1e30
    nv = cs.size
    lower = np.concatenate([np.where(np.isfinite(lbs), lbs, -big), [rhs]])
    upper = np.concatenate([np.full(nv, big), [rhs]])
    sense = np.concatenate([np.zeros(nv), [5]]).astype(np.int32)  # 5: equality
    x, _, flag, _ = daqp.solve(H, np.zeros(nv), np.ascontiguousarray(cs[None]), upper, lower, sense)
    if flag != 1:
        raise SolverError(f"ioc_kkt: the bounded least-squares QP failed (DAQP exit flag {flag})")
    return np.maximum(np.asarray(x), lbs) / scale, "qp"
