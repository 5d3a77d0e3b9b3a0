"""Weighted sum of asymmetric quadratic functions (WSAQF), the learned control Lyapunov
function of CLF-DM (chapter section 3.8; Khansari-Zadeh & Billard 2014, eq. 10-13):

    V(x) = x^T P^0 x + sum_{l=1}^{L} beta_l(x) (x^T P^l (x - mu^l))^2,
    beta_l(x) = 1 if x^T P^l (x - mu^l) >= 0 else 0,

for ``x`` relative to the target, with ``P^l`` symmetric positive definite. ``V`` is
positive definite with its unique minimum at 0 and continuously differentiable (each
asymmetric term enters squared, through ``max(s_l, 0)^2``).

It is learned by making its gradient oppose the demonstrated velocities: with
``psi_n = grad V(x_n) . xdot_n / (|grad V(x_n)| |xdot_n|)`` the objective is

    J = 1/N sum_n [(1 + w)/2 sign(psi_n) psi_n^2 + (1 - w)/2 psi_n^2],

(``psi_n^2`` where the demo climbs V, ``-w psi_n^2`` where it descends), minimized by IPOPT
over Cholesky factors of the ``P^l`` and the ``mu^l`` under the explicit constraints
``trace(P^0) = 1`` (``psi`` does not see the scale of V) and ``trace(P^l) <= trace_max``:
without the bound, IPOPT drives some ``P^l`` large, which gives V narrow curved valleys
(where ``beta_l`` switches on) that an explicit integrator with the demos' time step
zig-zags across instead of descending.
"""

from __future__ import annotations

import warnings

import casadi as ca
import numpy as np

from .._validation import finite_array
from ..exceptions import ConvergenceWarning, InputError


class WSAQF:
    """The function itself (numeric), in the coordinates it was learned in.

    Args:
        P: the matrices ``P^0 .. P^L``, shape (L + 1, D, D).
        mu: the centers ``mu^1 .. mu^L``, shape (L, D).
    """

    def __init__(self, P: np.ndarray, mu: np.ndarray) -> None:
        self.P = finite_array(P, "P", ndim=3)
        self.mu = finite_array(mu, "mu", ndim=2).reshape(self.P.shape[0] - 1, self.P.shape[1])

    @property
    def L(self) -> int:
        return int(self.mu.shape[0])

    def value_and_gradient(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``V(x)`` (N,) and ``grad V(x)`` (N, D) at points relative to the target (N, D)."""
        P0 = self.P[0]
        V = np.einsum("ni,ij,nj->n", x, P0, x)
        g = 2.0 * x @ P0
        for Pl, ml in zip(self.P[1:], self.mu):
            s = np.einsum("ni,ij,nj->n", x, Pl, x - ml)
            sp = np.maximum(s, 0.0)
            V = V + sp**2
            g = g + (2.0 * sp)[:, None] * ((2.0 * x - ml) @ Pl)  # grad s = P (2x - mu) (P symmetric)
        return V, g

    @classmethod
    def fit(
        cls,
        x: np.ndarray,
        xdot: np.ndarray,
        n_asym: int = 3,
        w: float = 1e-4,
        eps: float = 1e-3,
        max_iter: int = 300,
        mu0: np.ndarray | None = None,
        trace_max: float = 5.0,
    ) -> WSAQF:
        """Learn ``P^l, mu^l`` from positions relative to the target and velocities.

        Args:
            x: positions relative to the target (normalized units are best), shape (N, D).
            xdot: velocities, shape (N, D).
            n_asym: L, the number of asymmetric terms.
            w: the small reward of descending directions in J.
            eps: ``P^l = L_l L_l^T + eps I`` keeps them positive definite.
            max_iter: IPOPT iterations.
            mu0: initial centers (L, D); default: points of the data at regular quantiles of |x|.
            trace_max: bound on ``trace(P^l)``, l >= 1 (with ``trace(P^0) = 1``).

        Raises:
            InputError: fewer than 2 moving samples.
        """
        x = finite_array(x, "x", ndim=2)
        v = finite_array(xdot, "xdot", ndim=2)
        speed = np.linalg.norm(v, axis=1)
        keep = (speed > 1e-9 * max(speed.max(), 1e-300)) & (np.linalg.norm(x, axis=1) > 0)
        if keep.sum() < 2:
            raise InputError("WSAQF.fit: fewer than 2 samples with nonzero velocity away from the target")
        x, v = x[keep], v[keep] / speed[keep, None]
        N, D = x.shape
        L = int(n_asym)
        t = D * (D + 1) // 2
        rows, cols = np.tril_indices(D)
        ps = ca.SX.sym("p", t * (L + 1) + L * D)
        xs, vs = ca.SX.sym("x", D), ca.SX.sym("v", D)

        def P_of(l: int) -> ca.SX:
            Lm = ca.SX.zeros(D, D)
            for n, (r, c) in enumerate(zip(rows, cols)):
                Lm[int(r), int(c)] = ps[l * t + n]
            return Lm @ Lm.T + eps * ca.DM.eye(D)

        Ps = [P_of(l) for l in range(L + 1)]
        mus = [ps[t * (L + 1) + l * D : t * (L + 1) + (l + 1) * D] for l in range(L)]
        g = 2.0 * Ps[0] @ xs
        for Pl, ml in zip(Ps[1:], mus):
            s = ca.dot(xs, Pl @ (xs - ml))
            g = g + 2.0 * ca.fmax(s, 0.0) * (Pl @ (2.0 * xs - ml))
        psi = ca.dot(g, vs) / ca.sqrt(ca.sumsqr(g) + 1e-12)
        point = ca.Function("point", [ps, xs, vs], [(1 + w) / 2 * ca.sign(psi) * psi**2 + (1 - w) / 2 * psi**2])
        p = ca.MX.sym("p", ps.shape[0])
        J = ca.sum2(point.map(N, "serial")(p, ca.DM(x.T), ca.DM(v.T))) / N
        traces = ca.Function("tr", [ps], [ca.vertcat(*[ca.trace(P) for P in Ps])])(p)
        # initial guess: P^0 = I / D, P^l = I, mu^l at quantiles of the distance to the target
        L0 = np.linalg.cholesky(np.eye(D) * (1.0 / D - eps))
        Ll = np.eye(D)
        if mu0 is None:
            r = np.linalg.norm(x, axis=1)
            order = np.argsort(r)
            mu0 = x[order[((np.arange(1, L + 1) / (L + 1)) * (N - 1)).astype(int)]] if L else np.zeros((0, D))
        p0 = np.r_[L0[rows, cols], np.tile(Ll[rows, cols], L), np.asarray(mu0, float).ravel()]
        solver = ca.nlpsol("wsaqf", "ipopt", {"x": p, "f": J, "g": traces},
                           {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.max_iter": int(max_iter),
                            "ipopt.hessian_approximation": "limited-memory", "ipopt.tol": 1e-8})
        Ll = np.eye(D) * np.sqrt(min(1.0, trace_max / D) * 0.5)
        p0 = np.r_[L0[rows, cols], np.tile(Ll[rows, cols], L), np.asarray(mu0, float).ravel()]
        sol = solver(x0=p0, lbg=np.r_[1.0, np.zeros(L)], ubg=np.r_[1.0, np.full(L, trace_max)])
        stats = solver.stats()
        popt = np.asarray(sol["x"]).ravel()
        status = str(stats.get("return_status", ""))
        if not np.all(np.isfinite(popt)):
            warnings.warn(f"WSAQF: IPOPT returned non-finite values ({status}); using the quadratic start", ConvergenceWarning, stacklevel=2)
            popt = p0
        elif not stats.get("success", False) and status != "Maximum_Iterations_Exceeded":
            warnings.warn(f"WSAQF: IPOPT stopped with {status}; keeping its last iterate", ConvergenceWarning, stacklevel=2)
        Pf = ca.Function("P", [ps], Ps)
        P = np.array([np.asarray(m) for m in Pf(popt)]) if L else np.asarray(Pf(popt))[None]
        mu = popt[t * (L + 1) :].reshape(L, D)
        # an iterate stopped by max_iter may violate the (normalization) constraints slightly:
        # project back onto them (any positive definite P^l still gives a valid V)
        tr = np.trace(P, axis1=1, axis2=2)
        violation = float(max(abs(tr[0] - 1.0), *(np.maximum(tr[1:] - trace_max, 0.0)), 0.0))
        P[0] /= tr[0]
        if L:
            P[1:] *= np.minimum(1.0, trace_max / tr[1:])[:, None, None]
        out = cls(P, mu)
        out.constraint_violation_ = violation
        out.objective_ = float(ca.Function("J", [p], [J])(popt))
        out.objective_init_ = float(ca.Function("J", [p], [J])(p0))
        out.status_ = status
        return out
