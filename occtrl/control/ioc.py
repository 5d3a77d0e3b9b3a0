"""Inverse optimal control (IOC): the LQT cost (eq. 47) that explains demonstrations.

The forward problem: a system ``x_{t+1} = A_t x_t + B_t u_t`` tracks targets ``mu_t`` with
precisions ``Q_t`` and control weight ``R`` (:func:`~occtrl.control.lqt`). Learning the
weights in (47) is "a basic form of inverse optimal control" (chapter section 4.1). The
precisions are shared by the steps of a *segment* (a Reference state, an HSMM state, a
time window); ``segments`` labels each step (``-1``: free step, ``Q_t = 0``).

Three estimators, each returning an :class:`IOCResult`:

* :func:`ioc_variability` (a): minimal intervention — the precision is the inverse of the
  demonstrations' covariance, per step or pooled per segment. Needs no system.
* :func:`ioc_kkt` (b): the demonstrations must satisfy the optimality conditions of (47)::

      R u_t = B_t' lambda_{t+1},      lambda_t = A_t' lambda_{t+1} - Q_t (x_t - mu_t),   lambda_T = 0

  The costates are linear in the weights, so the stacked residual ``r = Phi theta`` is linear
  in ``theta = (Q_s, R)`` (and in ``q_s = Q_s mu_s`` when the targets are estimated too).
  ``min |Phi theta|^2`` with the scale fixed by ``trace(R) = m``, ``diag(Q) >= 0``: an
  equality-constrained least squares (exact on noiseless demos), a small QP when bounds
  become active, then a projection onto the PSD cone for full matrices (no SDP needed).
* :func:`ioc_bilevel` (c): minimize the mismatch between the demonstrations and the LQT
  solution from their starts. The LQT solution is written symbolically in CasADi in its
  condensed form ``u = (S^u' Q S^u + R)^{-1} S^u' Q (mu - S^x x_0)`` (eq. 50), in which the
  Hessian and gradient are linear in the entries of ``Q_s``; CasADi differentiates through
  the linear solve and IPOPT solves the outer problem. Robust to noise in the demos, at
  the cost of dense ``(T-1) m`` matrices (offline use).

All weights are returned with the scale fixed by ``trace(R) = m`` (``R = I`` for a scalar
``R``): compare with a true ``(Q, R)`` as ``Q m / trace(R)``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._validation import as_array, check_finite
from ..exceptions import ConvergenceWarning, InputError, SolverError
from ..reference import DEFAULT_REG, Reference, covariance_to_precision
from .lqt import lifted
from .system import LinearSystem


@dataclass
class IOCResult:
    """Recovered LQT weights.

    Attributes:
        Q: precisions per segment (S, n, n), scale fixed by ``trace(R) = m``.
        R: control weight (m, m) (None for :func:`ioc_variability`).
        mu: targets (T, n) used or estimated (per segment targets broadcast to steps).
        segments: segment label of each step (T,), -1 on free steps.
        residual: the method's objective at the solution: relative KKT residual
            ``|R u - B' lambda| / |R u|`` (kkt), RMS state mismatch (bilevel), ``nan``
            (variability).
        kkt_residual: relative KKT residual of the demos under the recovered weights
            (every method, when a system is given; else ``nan``).
        method: ``"variability"``, ``"kkt"`` or ``"bilevel"``.
        info: solver details (status, iterations, whether a projection was needed).
    """

    Q: np.ndarray
    R: np.ndarray | None
    mu: np.ndarray
    segments: np.ndarray
    residual: float
    kkt_residual: float
    method: str
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def Q_t(self) -> np.ndarray:
        """Precision of every step (T, n, n), zero on free steps."""
        n = self.Q.shape[-1]
        Qt = np.zeros((self.segments.size, n, n))
        on = self.segments >= 0
        Qt[on] = self.Q[self.segments[on]]
        return Qt

    def relative_error(self, Q_true: np.ndarray, R_true: Any) -> np.ndarray:
        """Relative Frobenius error of ``Q`` per segment against true weights, at the same scale.

        Args:
            Q_true: true precisions per segment (S, n, n).
            R_true: true control weight, scalar or (m, m); both are rescaled to
                ``trace(R) = m`` before comparing.

        Returns:
            errors (S,).
        """
        Q_true = np.asarray(Q_true, float)
        m = self.R.shape[0] if self.R is not None else 1
        R_true = np.asarray(R_true, float)
        tr = float(R_true) * m if R_true.ndim == 0 else float(np.trace(R_true))
        truth = Q_true * m / tr
        own = self.Q * (m / np.trace(self.R) if self.R is not None else 1.0)
        return np.linalg.norm(own - truth, axis=(1, 2)) / np.linalg.norm(truth, axis=(1, 2))

    def reference(self, dt: float | None = None) -> Reference:
        """The recovered cost as a :class:`Reference` (targets ``mu``, precisions ``Q_t``)."""
        return Reference(self.mu, self.Q_t, states=self.segments, dt=dt)


# ---------------------------------------------------------------------------- inputs
def _demos(X: Any, n: int | None = None) -> np.ndarray:
    """Demonstrations as (M, T, n): an array (M, T, n) or (T, n), or a list of (T, n) arrays."""
    if isinstance(X, np.ndarray) and X.ndim == 2:
        X = X[None]
    if isinstance(X, np.ndarray):
        arr = as_array(X, "demos", ndim=3)
    else:
        items = [as_array(x, f"demo {j}", ndim=2) for j, x in enumerate(X)]
        if not items:
            raise InputError("demos: no demonstration given")
        shapes = {x.shape for x in items}
        if len(shapes) > 1:
            raise InputError(f"demos: all demonstrations need the same shape (T, n); got {sorted(shapes)} (resample them)")
        arr = np.stack(items)
    for j, x in enumerate(arr):
        check_finite(x, f"demo {j}")
    if n is not None and arr.shape[2] != n:
        raise InputError(f"demos: state dimension {arr.shape[2]} does not match the system (n = {n})")
    if arr.shape[1] < 2:
        raise InputError("demos: need at least 2 steps")
    return arr


def _segments(segments: Any, T: int) -> np.ndarray:
    if segments is None:
        return np.zeros(T, dtype=int)
    s = np.asarray(segments)
    if s.shape != (T,) or s.dtype.kind not in "iu":
        raise InputError(f"segments: expected integer labels of shape ({T},), got {s.shape} {s.dtype}")
    s = s.astype(int)
    if (s < -1).any():
        raise InputError("segments: labels must be >= 0, or -1 for free steps")
    used = np.unique(s[s >= 0])
    if used.size == 0:
        raise InputError("segments: every step is free (-1)")
    if used.size != used.max() + 1:
        raise InputError(f"segments: labels must be 0 .. S-1 without gaps, got {used.tolist()}")
    return s


def _targets(mu: Any, T: int, n: int) -> np.ndarray | None:
    if mu is None:
        return None
    if isinstance(mu, Reference):
        mu = mu.mu
    mu = as_array(mu, "mu")
    if mu.shape == (n,):
        mu = np.broadcast_to(mu, (T, n)).copy()
    if mu.shape != (T, n):
        raise InputError(f"mu: expected ({n},) or ({T}, {n}), got {mu.shape}")
    check_finite(mu, "mu")
    return mu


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


def _sym_basis(n: int, form: str) -> np.ndarray:
    """Basis of diagonal (n, n, n) or symmetric (n(n+1)/2, n, n) matrices."""
    if form == "diag":
        return np.stack([np.outer(e, e) for e in np.eye(n)])
    if form == "full":
        out = []
        for a in range(n):
            for b in range(a, n):
                E = np.zeros((n, n))
                E[a, b] = E[b, a] = 1.0
                out.append(E)
        return np.stack(out)
    if form == "scalar":
        return np.eye(n)[None]
    raise InputError(f"form must be 'scalar', 'diag' or 'full', got {form!r}")


def _diag_mask(n: int, form: str) -> np.ndarray:
    """Which basis parameters are diagonal entries (bounded below by 0)."""
    if form in ("diag", "scalar"):
        return np.ones(1 if form == "scalar" else n, bool)
    return np.array([a == b for a in range(n) for b in range(a, n)])


def _psd(M: np.ndarray, floor: float = 0.0) -> tuple[np.ndarray, bool]:
    w, V = np.linalg.eigh(0.5 * (M + M.T))
    clipped = bool(w.min() < floor)
    return (V * np.maximum(w, floor)) @ V.T, clipped


# ---------------------------------------------------------------------------- KKT residual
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
    X = _demos(X, system.n)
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
    X = _demos(X, system.n)
    M, T, n = X.shape
    m = system.m
    if segments is None and isinstance(mu, Reference) and mu.states is not None:
        segments = mu.states
    seg = _segments(segments, T)
    S = int(seg.max()) + 1
    mu_arr = _targets(mu, T, n)
    if U is None:
        U, dyn_res = demo_controls(system, X)
    else:
        U = as_array(U, "U", ndim=3)
        if U.shape != (M, T - 1, m):
            raise InputError(f"U: expected {(M, T - 1, m)}, got {U.shape}")
        dyn_res = float("nan")
    A, B = system.matrices(T)
    EQ = _sym_basis(n, Q_form)
    ER = _sym_basis(m, R_form)
    nq, nr = EQ.shape[0], ER.shape[0]
    est_mu = mu_arr is None
    # Per-parameter contribution g_t to "Q_t (x_t - mu_t)" (the costate forcing), (P, M, T, n).
    nparam_q = S * nq + (S * n if est_mu else 0)
    G = np.zeros((nparam_q, M, T, n))
    E = X if est_mu else X - mu_arr
    for s in range(S):
        on = seg == s
        G[s * nq : (s + 1) * nq, :, on] = np.einsum("pij,mtj->pmti", EQ, E[:, on])
        if est_mu:  # -q_s: unit vectors, the same for every demo
            for i in range(n):
                G[S * nq + s * n + i, :, on, i] = -1.0
    # Costates: lambda_t = A_t' lambda_{t+1} - g_t (row form: lambda_t = lambda_{t+1} A_t - g_t).
    lam = np.zeros((nparam_q, M, n))
    Phi_q = np.empty((nparam_q, M, T - 1, m))
    for t in range(T - 1, 0, -1):
        lam = (lam @ A[t] if t < T - 1 else 0.0) - G[:, :, t]
        Phi_q[:, :, t - 1] = -lam @ B[t - 1]  # residual R u_{t-1} - B' lambda_t
    Phi_r = np.einsum("pij,mtj->pmti", ER, U)
    Phi = np.concatenate([Phi_q, Phi_r]).reshape(nparam_q + nr, -1).T
    # Normalization trace(R) = m, lower bounds on diagonal entries.
    c = np.zeros(nparam_q + nr)
    c[nparam_q:] = np.trace(ER, axis1=1, axis2=2)
    lb = np.full(nparam_q + nr, -np.inf)
    qmask = np.tile(_diag_mask(n, Q_form), S)
    lb[: S * nq][qmask] = 0.0
    lb[nparam_q:][_diag_mask(m, R_form)] = 0.0
    theta, status = _constrained_lsq(Phi, c, float(m), lb)
    Qs = np.einsum("sp,pij->sij", theta[: S * nq].reshape(S, nq), EQ)
    Rm = np.einsum("p,pij->ij", theta[nparam_q:], ER)
    projected = False
    for s in range(S):
        Qs[s], pq = _psd(Qs[s])
        projected |= pq
    Rm, pr = _psd(Rm, floor=1e-12 * m)
    projected |= pr
    if est_mu:
        q = theta[S * nq : nparam_q].reshape(S, n)
        mus = np.stack([np.linalg.lstsq(Qs[s], q[s], rcond=1e-10)[0] for s in range(S)])
        mu_arr = np.zeros((T, n))
        mu_arr[seg >= 0] = mus[seg[seg >= 0]]
    resid = float(np.linalg.norm(Phi @ theta) / max(np.linalg.norm(Phi[:, nparam_q:] @ theta[nparam_q:]), 1e-300))
    res = IOCResult(Qs, Rm, mu_arr, seg, resid, float("nan"), "kkt",
                    {"status": status, "projected": projected, "dynamics_residual": dyn_res})  # fmt: skip
    res.kkt_residual = kkt_residual(system, X, res.Q_t, mu_arr, Rm, U)
    return res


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
    import proxsuite  # bounds are active: a small convex QP

    H = Ps.T @ Ps
    bounded = np.isfinite(lbs)
    C = np.eye(cs.size)[bounded]
    res = proxsuite.proxqp.dense.solve(
        H, np.zeros(cs.size), cs[None], np.array([rhs]), C, lbs[bounded], np.full(C.shape[0], 1e20),
        eps_abs=1e-12, eps_rel=0.0, max_iter=10000,
    )  # fmt: skip
    status = str(res.info.status).split(".")[-1]
    if "SOLVED" not in status:
        raise SolverError(f"ioc_kkt: the bounded least-squares QP failed ({status})")
    return np.maximum(res.x, lbs) / scale, "qp"


# ---------------------------------------------------------------------------- variability (a)
def ioc_variability(
    X: Any,
    segments: Any = None,
    reg: float = DEFAULT_REG,
    per_step: bool = False,
    system: LinearSystem | None = None,
    R: Any = None,
) -> IOCResult:
    """Minimal-intervention precisions from the demonstrations' variability (method a).

    The target is the mean over demos at each step; the precision is the inverse of the
    covariance of the demos around it, pooled over the steps of a segment (or per step
    with ``per_step=True``, where ``Q`` has one entry per step and ``segments = arange(T)``).

    Args:
        X: demonstrations (M, T, n) (or a list of (T, n)); M >= 2.
        segments: labels per step (T,), -1 for free steps; default one segment.
        reg: added to the covariances before inversion, in squared units of ``X``.
        per_step: one precision per step instead of per segment.
        system, R: optional; with them ``kkt_residual`` tells how far the demos are from
            optimal for these weights.
    """
    X = _demos(X)
    M, T, n = X.shape
    if M < 2:
        raise InputError("ioc_variability: need at least 2 demonstrations to estimate a variability")
    seg = np.arange(T) if per_step else _segments(segments, T)
    mu = X.mean(axis=0)
    D = X - mu
    S = int(seg.max()) + 1
    cov = np.empty((S, n, n))
    for s in range(S):
        d = D[:, seg == s].reshape(-1, n)
        cov[s] = d.T @ d / max(d.shape[0] - (seg == s).sum(), 1)  # one mean per step estimated
    Q = covariance_to_precision(cov, reg)
    res = IOCResult(Q, None, mu, seg, float("nan"), float("nan"), "variability", {"cov": cov})
    if system is not None:
        from .lqt import control_weights

        Rm = control_weights(1.0 if R is None else R, system.m, T)
        res.R = Rm
        res.kkt_residual = kkt_residual(system, X, res.Q_t, mu, Rm)
    return res


# ---------------------------------------------------------------------------- bilevel (c)
def ioc_bilevel(
    system: LinearSystem,
    X: Any,
    mu: Any,
    segments: Any = None,
    Q_form: str = "diag",
    R: Any = None,
    init: IOCResult | np.ndarray | None = None,
    max_iter: int = 100,
    verbose: bool = False,
) -> IOCResult:
    """Inverse LQT by matching the LQT solution to the demos, through CasADi and IPOPT (method c).

    ``min_Q  sum_j |x^LQT(Q; x0_j) - x_j|^2 / (M T)`` over the precisions of each segment
    (diagonal ``>= 0``, or full as ``L L'``), with ``R`` fixed to set the scale.

    Args:
        system: the :class:`LinearSystem`.
        X: state demonstrations (M, T, n); their first states are the starts.
        mu: targets (T, n), (n,) or a :class:`Reference`.
        segments: labels per step (T,), -1 for free steps.
        Q_form: ``"diag"`` or ``"full"``.
        R: the fixed control weight, scalar or (m, m) (default ``I``); the result is
            rescaled to ``trace(R) = m``.
        init: initial precisions (S, n, n) or a previous :class:`IOCResult` (e.g. from
            :func:`ioc_kkt`); default ``I``.
        max_iter: IPOPT iterations.
        verbose: print IPOPT's log.

    Returns:
        :class:`IOCResult`; ``residual`` is the RMS state mismatch at the optimum.
    """
    import casadi as ca

    from .lqt import control_weights

    if not isinstance(system, LinearSystem):
        raise InputError(f"system: expected an occtrl LinearSystem, got {type(system).__name__}")
    X = _demos(X, system.n)
    M, T, n = X.shape
    m = system.m
    if segments is None and isinstance(mu, Reference) and mu.states is not None:
        segments = mu.states
    seg = _segments(segments, T)
    S = int(seg.max()) + 1
    mu_arr = _targets(mu, T, n)
    if mu_arr is None:
        raise InputError("ioc_bilevel: the targets mu are required (estimate them with ioc_kkt(mu=None))")
    Rm = control_weights(1.0 if R is None else R, m, T)
    if Rm.ndim != 2:
        raise InputError("ioc_bilevel: R must be constant (scalar or (m, m))")
    Sx, Su = (S_.toarray() for S_ in lifted(system, T))
    Su3 = Su.reshape(T, n, -1)  # block rows S_t (n, (T-1) m)
    x0 = X[:, 0]
    C = mu_arr[None] - (Sx @ x0.T).T.reshape(M, T, n)  # mu_t - S^x_t x0_j   (M, T, n)
    EQ = _sym_basis(n, Q_form)
    nq = EQ.shape[0]
    # H(Q) = sum_{s,p} Q_s[p] H_sp + R_s ;  g_j(Q) = sum_{s,p} Q_s[p] g_spj   (eq. 50, linear in Q)
    Hb, Gb = [], []
    for s in range(S):
        on = seg == s
        for E in EQ:
            Hb.append(np.einsum("tak,ab,tbl->kl", Su3[on], E, Su3[on]))
            Gb.append(np.einsum("tak,ab,mtb->km", Su3[on], E, C[:, on]))
    Rs = np.kron(np.eye(T - 1), Rm)
    # parameters: diag -> Q_s[p] = exp(phi) (scale-free steps, Q >= 0); full -> Cholesky entries of L_s
    if Q_form == "diag":
        theta = ca.MX.sym("log_q", S * nq)
        coeffs = ca.exp(theta)
    elif Q_form == "full":
        ntri = n * (n + 1) // 2
        theta = ca.MX.sym("l", S * ntri)
        parts = []
        rows, cols = np.tril_indices(n)
        for s in range(S):
            Ls = ca.MX.zeros(n, n)
            for k, (a, b) in enumerate(zip(rows, cols)):
                Ls[a, b] = theta[s * ntri + k]
            Qs = Ls @ Ls.T
            parts += [Qs[a, b] for a in range(n) for b in range(a, n)]
        coeffs = ca.vertcat(*parts)
    else:
        raise InputError(f"Q_form must be 'diag' or 'full', got {Q_form!r}")
    nu = Su.shape[1]
    # one matrix-vector product each: vec(H) = vec(R) + [vec H_1 ... vec H_P] c
    H = ca.reshape(ca.DM(Rs.reshape(-1, 1)) + ca.DM(np.stack([h.reshape(-1, order="F") for h in Hb], 1)) @ coeffs, nu, nu)
    G = ca.reshape(ca.DM(np.stack([g.reshape(-1, order="F") for g in Gb], 1)) @ coeffs, nu, M)
    Uopt = ca.solve(H, G)  # (T-1) m x M: differentiable linear solve
    Xopt = ca.DM(Su) @ Uopt + ca.DM(Sx @ x0.T)  # T n x M
    target = X.transpose(1, 2, 0).reshape(T * n, M)
    err = Xopt - ca.DM(target)
    f = ca.sumsqr(err) / (M * T)
    # initial guess
    Q0 = np.broadcast_to(np.eye(n), (S, n, n)) if init is None else (init.Q if isinstance(init, IOCResult) else init)
    Q0 = as_array(Q0, "init", ndim=3)
    if Q0.shape != (S, n, n):
        raise InputError(f"init: expected ({S}, {n}, {n}) precisions, got {Q0.shape}")
    if isinstance(init, IOCResult) and init.R is not None:  # rescale to the fixed R
        Q0 = Q0 * np.trace(Rm) / max(np.trace(init.R), 1e-300)
    if Q_form == "diag":
        x_init = np.log(np.concatenate([np.maximum(np.diag(q), 1e-8 * max(np.abs(q).max(), 1.0)) for q in Q0]))
    else:
        x_init = np.concatenate(
            [np.linalg.cholesky(_psd(q, 1e-6 * max(np.trace(q), 1e-6))[0])[np.tril_indices(n)] for q in Q0]
        )
    # IPOPT's tolerances are absolute: scale the objective to 1 at the initial guess.
    f0 = float(ca.Function("f0", [theta], [f])(x_init))
    nlp = {"x": theta, "f": f / max(f0, 1e-300)}
    opts = {
        "ipopt.max_iter": int(max_iter),
        "ipopt.tol": 1e-12,
        "ipopt.print_level": 5 if verbose else 0,
        "print_time": bool(verbose),
        "ipopt.sb": "yes",
    }
    solver = ca.nlpsol("ioc_bilevel", "ipopt", nlp, opts)
    if Q_form == "diag":  # weights within 1e-10 .. 1e10 of trace(R)/m: the fit is flat towards
        # infinite weights once a target is tracked tightly, keep IPOPT off that plateau
        w = np.log(np.trace(Rm) / m)
        sol = solver(x0=np.clip(x_init, w - 23, w + 23), lbx=w - 23.0, ubx=w + 23.0)
    else:
        sol = solver(x0=x_init)
    stats = solver.stats()
    status = stats.get("return_status", "")
    if not stats.get("success", False) and status != "Solved_To_Acceptable_Level":
        if status in ("Maximum_Iterations_Exceeded", "Search_Direction_Becomes_Too_Small"):
            warnings.warn(f"ioc_bilevel: IPOPT stopped with {status}", ConvergenceWarning, stacklevel=2)
        else:
            raise SolverError(f"ioc_bilevel: IPOPT failed ({status})")
    th = np.asarray(sol["x"]).ravel()
    coeff_fn = ca.Function("coeffs", [theta], [coeffs])
    qv = np.asarray(coeff_fn(th)).ravel().reshape(S, nq)
    Qs = np.einsum("sp,pij->sij", qv, EQ)
    scale = m / np.trace(Rm)  # report with trace(R) = m
    res = IOCResult(Qs * scale, Rm * scale, mu_arr, seg, float(np.sqrt(float(sol["f"]) * max(f0, 1e-300) / n)), float("nan"),
                    "bilevel", {"status": status, "iterations": stats.get("iter_count")})  # fmt: skip
    res.kkt_residual = kkt_residual(system, X, res.Q_t, mu_arr, res.R)
    return res


__all__ = [
    "IOCResult",
    "demo_controls",
    "ioc_bilevel",
    "ioc_kkt",
    "ioc_variability",
    "kkt_residual",
]
