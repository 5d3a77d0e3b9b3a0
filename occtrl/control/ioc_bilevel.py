"""Inverse LQT by matching the LQT solution to the demonstrations (method c of :mod:`occtrl.control.ioc`).

``min_Q  sum_j |x^LQT(Q; x0_j) - x_j|^2 / (M T)`` over the precisions of each segment
(diagonal ``>= 0``, or full as ``L L'``), with ``R`` fixed to set the scale, solved by IPOPT
on a CasADi model of the LQT (eq. 47). The inner LQT enters in one of two equivalent forms:

* ``"full-space"`` (default): the LQT trajectories ``x_j, u_j`` and costates ``lambda_j`` of
  every demo are variables, tied to ``Q`` by the LQT optimality conditions (dynamics,
  stationarity in ``x`` and ``u``) as equality constraints. The inner problem is an
  unconstrained strictly convex QP, so these conditions define its solution exactly; IPOPT
  differentiates them (sparse, exact Hessian) — the implicit derivative of the LQT solution.
  O(T) per iteration.
* ``"condensed"``: ``u(Q) = (S^u' Q S^u + R)^{-1} S^u' Q (mu - S^x x_0)`` (eq. 50) as a
  CasADi expression, differentiated through the (dense, ``(T-1) m``) linear solve. O(T^3)
  per iteration; kept as a cross-check for small horizons.

Both reach the same optimum; robust to noise in the demos where :func:`~occtrl.control.ioc_kkt`
is not.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validation import as_array, check_count
from ..exceptions import ConvergenceWarning, InputError, SolverError
from ..reference import Reference
from ._ioc_basis import psd_projection, sym_basis
from ._ioc_inputs import prepare
from .ioc_kkt import kkt_residual
from .ioc_result import IOCResult
from .lqt import lifted
from .system import LinearSystem


def ioc_bilevel(
    system: LinearSystem,
    X: Any,
    mu: Any,
    segments: Any = None,
    Q_form: str = "diag",
    R: Any = None,
    init: IOCResult | np.ndarray | None = None,
    formulation: str = "full-space",
    max_iter: int = 100,
    verbose: bool = False,
) -> IOCResult:
    """Inverse LQT by matching the LQT solution to the demos, through CasADi and IPOPT (method c).

    ``min_Q  sum_j |x^LQT(Q; x0_j) - x_j|^2 / (M T)`` over the precisions of each segment,
    with ``R`` fixed to set the scale; the two formulations of the inner LQT are described
    in :mod:`occtrl.control.ioc_bilevel`.

    Args:
        system: the :class:`LinearSystem`.
        X: state demonstrations (M, T, n); their first states are the starts.
        mu: targets (T, n), (n,) or a :class:`Reference` (its ``states`` are the segments).
        segments: labels per step (T,), -1 for free steps.
        Q_form: ``"diag"`` or ``"full"``.
        R: the fixed control weight, scalar or (m, m) (default ``I``); the result is
            rescaled to ``trace(R) = m``.
        init: initial precisions (S, n, n) or a previous :class:`IOCResult` (e.g. from
            :func:`ioc_kkt`); default ``I``.
        formulation: ``"full-space"`` (sparse, O(T) per iteration) or ``"condensed"``
            (dense, O(T^3), a cross-check for small horizons).
        max_iter: IPOPT iterations.
        verbose: print IPOPT's log.

    Returns:
        :class:`IOCResult`; ``residual`` is the RMS state mismatch at the optimum.
    """
    import casadi as ca

    from .lqt import control_weights

    if not isinstance(system, LinearSystem):
        raise InputError(f"system: expected an occtrl LinearSystem, got {type(system).__name__}")
    if formulation not in ("full-space", "condensed"):
        raise InputError(f"formulation must be 'full-space' or 'condensed', got {formulation!r}")
    max_iter = check_count(max_iter, "ioc_bilevel: max_iter (IPOPT iterations)", minimum=0, maximum=10**6)
    X, seg, mu_arr = prepare(system, X, mu, segments)
    m = system.m
    if mu_arr is None:
        raise InputError("ioc_bilevel: the targets mu are required (estimate them with ioc_kkt(mu=None))")
    Rm = control_weights(1.0 if R is None else R, m, X.shape[1])
    if Rm.ndim != 2:
        raise InputError("ioc_bilevel: R must be constant (scalar or (m, m))")
    EQ = sym_basis(X.shape[2], Q_form)
    Q0, fit0, start = _start_weights(system, X, mu_arr, seg, Rm, init)
    exact = fit0 <= 1e-10 * float(np.sqrt(np.mean(X**2)))  # the start already explains the demos
    theta_init, lb_theta, ub_theta = _start_parameters(Q0, Rm, Q_form)
    build = _condensed_problem if formulation == "condensed" else _full_space_problem
    outer = build(ca, system, X, mu_arr, seg, EQ, Rm, Q_form, Q0, theta_init, lb_theta, ub_theta)
    Qs, status, stats = _solve(ca, outer, EQ, max_iter, verbose)
    if not stats.get("success", False) and status != "Solved_To_Acceptable_Level":
        if exact:  # nothing to improve (noiseless demos and an exact KKT start)
            Qs, status = np.array(Q0), "Start_Fits_Exactly"
        elif status in ("Maximum_Iterations_Exceeded", "Search_Direction_Becomes_Too_Small"):
            warnings.warn(f"ioc_bilevel: IPOPT stopped with {status}", ConvergenceWarning, stacklevel=2)
        else:
            raise SolverError(f"ioc_bilevel: IPOPT failed ({status})")
    scale = m / np.trace(Rm)  # report with trace(R) = m
    info = {"status": status, "ipopt_status": stats.get("return_status", ""), "iterations": stats.get("iter_count"),
            "formulation": formulation, "start": start}  # fmt: skip
    res = IOCResult(Qs * scale, Rm * scale, mu_arr, seg, float("nan"), float("nan"), "bilevel", info)
    # residual: the RMS mismatch of the LQT solution at the recovered weights (recomputed
    # exactly, whatever the formulation's constraint tolerance)
    res.residual = _rollout_mismatch(system, X, mu_arr, seg, res.Q, res.R)
    res.kkt_residual = kkt_residual(system, X, res.Q_t, mu_arr, res.R)
    return res


@dataclass(frozen=True)
class _OuterProblem:
    """The outer NLP: weight parameters ``theta`` (CasADi symbols), the basis coefficients
    of every ``Q_s`` as expressions of them, the box of ``theta`` (1-D arrays), and the
    NLP's variables ``x`` (``theta``, then the inner variables of the full-space form), their
    initial values and bounds, objective ``f`` and equality constraints ``g`` (None: none)."""

    theta: Any
    coeffs: Any
    lb_theta: np.ndarray
    ub_theta: np.ndarray
    x: Any
    x0: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    f: Any
    g: Any


def _start_weights(
    system: LinearSystem, X: np.ndarray, mu: np.ndarray, seg: np.ndarray, Rm: np.ndarray,
    init: IOCResult | np.ndarray | None,
) -> tuple[np.ndarray, float, str]:  # fmt: skip
    """Initial precisions (S, n, n), their rollout mismatch and which start they are.

    The given ones or I, whichever the demos fit better. A KKT estimate from noisy demos can
    be far off (near-zero weights, where the LQT barely depends on Q and IPOPT crawls: 6.9e5
    relative error after 1000 iterations at 1 % noise in problems/ioc_experiment.py, against
    0.5 % from I).
    """
    S, n = int(seg.max()) + 1, X.shape[2]
    identity = np.broadcast_to(np.eye(n), (S, n, n))
    Q0 = identity if init is None else (init.Q if isinstance(init, IOCResult) else init)
    Q0 = as_array(Q0, "init", ndim=3)
    if Q0.shape != (S, n, n):
        raise InputError(f"init: expected ({S}, {n}, {n}) precisions, got {Q0.shape}")
    if isinstance(init, IOCResult) and init.R is not None:  # rescale to the fixed R
        Q0 = Q0 * np.trace(Rm) / max(np.trace(init.R), 1e-300)
    start, fit0 = ("init" if init is not None else "identity"), _rollout_mismatch(system, X, mu, seg, Q0, Rm)
    if init is not None and (fit_id := _rollout_mismatch(system, X, mu, seg, identity, Rm)) < fit0:
        Q0, fit0, start = identity, fit_id, "identity (fits the demos better than init)"
    return Q0, fit0, start


def _start_parameters(Q0: np.ndarray, Rm: np.ndarray, Q_form: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Parameters of the initial precisions (see :func:`_weight_parameters`) and their box."""
    n, m = Q0.shape[-1], Rm.shape[0]
    if Q_form == "diag":
        theta_init = np.log(np.concatenate([np.maximum(np.diag(q), 1e-8 * max(np.abs(q).max(), 1.0)) for q in Q0]))
        w = np.log(np.trace(Rm) / m)  # weights within 1e-10 .. 1e10 of trace(R)/m: the fit is flat
        theta_init = np.clip(theta_init, w - 23, w + 23)  # towards infinite weights, keep off it
        return theta_init, np.full(theta_init.size, w - 23.0), np.full(theta_init.size, w + 23.0)
    theta_init = np.concatenate(
        [np.linalg.cholesky(psd_projection(q, 1e-6 * max(np.trace(q), 1e-6))[0])[np.tril_indices(n)] for q in Q0]
    )
    return theta_init, np.full(theta_init.size, -np.inf), np.full(theta_init.size, np.inf)


def _condensed_problem(
    ca: Any, system: LinearSystem, X: np.ndarray, mu: np.ndarray, seg: np.ndarray, EQ: np.ndarray, Rm: np.ndarray,
    Q_form: str, Q0: np.ndarray, theta_init: np.ndarray, lb_theta: np.ndarray, ub_theta: np.ndarray,
) -> _OuterProblem:  # fmt: skip
    """The outer problem on the condensed LQT (eq. 50): the weight parameters only (MX).
    ``Q0`` is not needed here; both builders take the same arguments."""
    theta, coeffs = _weight_parameters(ca, ca.MX, X.shape[2], int(seg.max()) + 1, Q_form)
    f = _condensed_mismatch(ca, system, X, mu, seg, EQ, Rm, coeffs)
    return _OuterProblem(theta, coeffs, lb_theta, ub_theta, theta, theta_init, lb_theta, ub_theta, f, None)


def _full_space_problem(
    ca: Any, system: LinearSystem, X: np.ndarray, mu: np.ndarray, seg: np.ndarray, EQ: np.ndarray, Rm: np.ndarray,
    Q_form: str, Q0: np.ndarray, theta_init: np.ndarray, lb_theta: np.ndarray, ub_theta: np.ndarray,
) -> _OuterProblem:  # fmt: skip
    """The outer problem with the LQT's optimality conditions as constraints (SX), started
    from the LQT solutions at the initial weights."""
    from .lqt import lqt

    M, T, n = X.shape
    theta, coeffs = _weight_parameters(ca, ca.SX, n, int(seg.max()) + 1, Q_form)
    if Q_form == "diag":
        # constraints bilinear in (Q, x) rather than in (exp(phi), x): better Newton steps;
        # weights relative to the initial ones, bounded below like the log parameters
        # above, not above: IPOPT's barrier pulls a weight the demos barely determine
        # towards the middle of its box, and the middle of [1e-10, 1e10] is 5e9 (with
        # that bound the weights of ioc_experiment drifted there: 6.9e5 relative error)
        q0 = np.exp(theta_init)
        coeffs = ca.DM(q0) * theta
        lb_theta, ub_theta = np.exp(lb_theta) / q0, np.full(q0.size, np.inf)
        theta_init = np.ones_like(q0)
    Qt0 = np.zeros((T, n, n))
    Qt0[seg >= 0] = Q0[seg[seg >= 0]]
    ref0 = Reference(mu, Qt0)
    inner = [lqt(system, ref0, R=Rm, x0=X[j, 0]) for j in range(M)]
    f, g, z, z_init = _full_space_conditions(ca, system, X, mu, seg, EQ, Rm, coeffs, inner)
    lbw = np.concatenate([lb_theta, np.full(z_init.size, -np.inf)])
    ubw = np.concatenate([ub_theta, np.full(z_init.size, np.inf)])
    w_init = np.concatenate([theta_init, z_init])
    return _OuterProblem(theta, coeffs, lb_theta, ub_theta, ca.vertcat(theta, z), w_init, lbw, ubw, f, g)


def _solve(
    ca: Any, outer: _OuterProblem, EQ: np.ndarray, max_iter: int, verbose: bool
) -> tuple[np.ndarray, str, dict[str, Any]]:
    """Solve the outer problem with IPOPT: precisions (S, n, n), IPOPT's status, its stats."""
    # IPOPT's tolerances are absolute: scale the objective to 1 at the initial guess.
    f0 = max(float(ca.Function("f0", [outer.x], [outer.f])(outer.x0)), 1e-300)
    nlp = {"x": outer.x, "f": outer.f / f0}
    if outer.g is not None:
        nlp["g"] = outer.g
    opts = {
        "ipopt.max_iter": max_iter,
        "ipopt.tol": 1e-12,
        "ipopt.print_level": 5 if verbose else 0,
        "print_time": bool(verbose),
        "ipopt.sb": "yes",
    }
    solver = ca.nlpsol("ioc_bilevel", "ipopt", nlp, opts)
    args = {"x0": outer.x0, "lbx": outer.lbx, "ubx": outer.ubx}
    if outer.g is not None:
        args["lbg"] = args["ubg"] = 0.0
    sol = solver(**args)
    stats = solver.stats()
    # IPOPT relaxes bounds by bound_relax_factor (1e-8): a weight at its lower bound can come
    # back slightly negative (an indefinite Q at T = 12 in ioc_experiment); clip to the box
    th = np.clip(np.asarray(sol["x"]).ravel()[: outer.theta.numel()], outer.lb_theta, outer.ub_theta)
    qv = np.asarray(ca.Function("coeffs", [outer.theta], [outer.coeffs])(th)).ravel().reshape(-1, EQ.shape[0])
    return np.einsum("sp,pij->sij", qv, EQ), stats.get("return_status", ""), stats


def _weight_parameters(ca: Any, sym: Any, n: int, S: int, Q_form: str) -> tuple[Any, Any]:
    """Decision variables and the basis coefficients of every ``Q_s`` (see :func:`~occtrl.control._ioc_basis.sym_basis`).

    diag: ``Q_s[a, a] = exp(phi)`` (positive, and steps in phi are relative); full:
    ``Q_s = L_s L_s'`` with the lower-triangular entries of ``L_s`` as variables.
    """
    if Q_form == "diag":
        theta = sym.sym("log_q", S * n)
        return theta, ca.exp(theta)
    if Q_form == "full":
        ntri = n * (n + 1) // 2
        theta = sym.sym("l", S * ntri)
        rows, cols = np.tril_indices(n)
        parts = []
        for s in range(S):
            Ls = sym.zeros(n, n)
            for k, (a, b) in enumerate(zip(rows, cols)):
                Ls[a, b] = theta[s * ntri + k]
            Qs = Ls @ Ls.T
            parts += [Qs[a, b] for a in range(n) for b in range(a, n)]
        return theta, ca.vertcat(*parts)
    raise InputError(f"Q_form must be 'diag' or 'full', got {Q_form!r}")


def _rollout_mismatch(system: LinearSystem, X: np.ndarray, mu: np.ndarray, seg: np.ndarray, Qs: np.ndarray, R: np.ndarray) -> float:
    """RMS difference between the demos (M, T, n) and the LQT solutions from their starts
    under precisions ``Qs`` (S, n, n) per segment and control weight ``R``."""
    from .lqt import lqt

    Qt = np.zeros((X.shape[1], *Qs.shape[1:]))
    Qt[seg >= 0] = Qs[seg[seg >= 0]]
    ref = Reference(mu, Qt)
    fit = np.stack([lqt(system, ref, R=R, x0=x[0]).x for x in X])
    return float(np.sqrt(np.mean((fit - X) ** 2)))


def _condensed_mismatch(
    ca: Any, system: LinearSystem, X: np.ndarray, mu: np.ndarray, seg: np.ndarray, EQ: np.ndarray,
    Rm: np.ndarray, coeffs: Any,
) -> Any:  # fmt: skip
    """Mismatch of the condensed LQT (eq. 50) with the demos, an MX expression of ``coeffs``."""
    M, T, n = X.shape
    S = int(seg.max()) + 1
    Sx, Su = (S_.toarray() for S_ in lifted(system, T))
    Su3 = Su.reshape(T, n, -1)  # block rows S_t (n, (T-1) m)
    x0 = X[:, 0]
    C = mu[None] - (Sx @ x0.T).T.reshape(M, T, n)  # mu_t - S^x_t x0_j   (M, T, n)
    # H(Q) = sum_{s,p} Q_s[p] H_sp + R_s ;  g_j(Q) = sum_{s,p} Q_s[p] g_spj   (linear in Q)
    Hb, Gb = [], []
    for s in range(S):
        on = seg == s
        for E in EQ:
            Hb.append(np.einsum("tak,ab,tbl->kl", Su3[on], E, Su3[on]))
            Gb.append(np.einsum("tak,ab,mtb->km", Su3[on], E, C[:, on]))
    nu = Su.shape[1]
    Rs = np.kron(np.eye(T - 1), Rm)
    # one matrix-vector product each: vec(H) = vec(R) + [vec H_1 ... vec H_P] c
    Hcols = ca.DM(np.stack([h.reshape(-1, order="F") for h in Hb], 1))
    Gcols = ca.DM(np.stack([g.reshape(-1, order="F") for g in Gb], 1))
    H = ca.reshape(ca.DM(Rs.reshape(-1, 1)) + Hcols @ coeffs, nu, nu)
    G = ca.reshape(Gcols @ coeffs, nu, M)
    U = ca.solve(H, G, "ldl")  # (T-1) m x M: differentiable linear solve (H is SPD)
    Xopt = ca.DM(Su) @ U + ca.DM(Sx @ x0.T)  # T n x M
    target = X.transpose(1, 2, 0).reshape(T * n, M)
    return ca.sumsqr(Xopt - ca.DM(target)) / (M * T)


def _full_space_conditions(
    ca: Any, system: LinearSystem, X: np.ndarray, mu: np.ndarray, seg: np.ndarray, EQ: np.ndarray,
    Rm: np.ndarray, coeffs: Any, inner: list[Any],
) -> tuple[Any, Any, Any, np.ndarray]:  # fmt: skip
    """Mismatch, LQT optimality conditions, inner variables and their initial values (SX).

    Per demo j, with x_0 fixed and lambda_T = 0 (0-based steps, see :func:`ioc_kkt`)::

        x_{t+1} - A_t x_t - B_t u_t = 0                       t = 0 .. T-2
        Q_t (x_t - mu_t) + lambda_t - A_t' lambda_{t+1} = 0   t = 1 .. T-1
        R u_t - B_t' lambda_{t+1} = 0                         t = 0 .. T-2
    """
    M, T, n = X.shape
    m = system.m
    S = int(seg.max()) + 1
    nq = EQ.shape[0]
    Qsym = [sum((coeffs[s * nq + p] * ca.DM(EQ[p]) for p in range(nq)), ca.SX.zeros(n, n)) for s in range(S)]
    A, B = system.matrices(T)
    tv = system.time_varying
    Rd = ca.DM(Rm)
    cols_of = [np.flatnonzero(seg[1:] == s) for s in range(S)]  # columns of x_1 .. x_{T-1}
    f = 0
    g, z, z_init = [], [], []
    for j in range(M):
        Xv = ca.SX.sym(f"x{j}", n, T - 1)  # x_1 .. x_{T-1}
        Uv = ca.SX.sym(f"u{j}", m, T - 1)  # u_0 .. u_{T-2}
        Lv = ca.SX.sym(f"lam{j}", n, T - 1)  # lambda_1 .. lambda_{T-1}
        Xall = ca.horzcat(ca.DM(X[j, 0]), Xv)
        Lnext = ca.horzcat(Lv[:, 1:], ca.SX.zeros(n, 1))  # lambda_{t+1} for t = 1 .. T-1
        E = Xv - ca.DM(mu[1:].T)
        QE = ca.SX.zeros(n, T - 1)
        for s in range(S):
            if cols_of[s].size:
                QE[:, cols_of[s].tolist()] = Qsym[s] @ E[:, cols_of[s].tolist()]
        if tv:
            dyn = ca.horzcat(*[Xv[:, t] - ca.DM(A[t]) @ Xall[:, t] - ca.DM(B[t]) @ Uv[:, t] for t in range(T - 1)])
            AtL = ca.horzcat(*[ca.DM(A[t + 1].T) @ Lnext[:, t] for t in range(T - 2)], ca.SX.zeros(n, 1))
            BtL = ca.horzcat(*[ca.DM(B[t].T) @ Lv[:, t] for t in range(T - 1)])
        else:
            dyn = Xv - ca.DM(A[0]) @ Xall[:, :-1] - ca.DM(B[0]) @ Uv
            AtL = ca.DM(A[0].T) @ Lnext
            BtL = ca.DM(B[0].T) @ Lv
        g += [ca.vec(dyn), ca.vec(QE + Lv - AtL), ca.vec(Rd @ Uv - BtL)]
        f += ca.sumsqr(Xv - ca.DM(X[j, 1:].T))
        z += [ca.vec(Xv), ca.vec(Uv), ca.vec(Lv)]
        # initial values: the LQT solution at the initial weights and its costates
        x, u = inner[j].x, inner[j].u
        Q0 = inner[j].reference.Q
        lam = np.zeros((T, n))
        for t in range(T - 1, 0, -1):
            nxt = A[t].T @ lam[t + 1] if t < T - 1 else 0.0
            lam[t] = nxt - Q0[t] @ (x[t] - mu[t])
        z_init += [x[1:].T.ravel(order="F"), u.T.ravel(order="F"), lam[1:].T.ravel(order="F")]
    return f / (M * T), ca.vertcat(*g), ca.vertcat(*z), np.concatenate(z_init)
