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

The centers are bounded too, ``|mu^l_d| <= mu_max max_n |x_n|``: every switching surface
``s_l = 0`` passes through the target, where ``s_l ~ -x^T P^l mu^l``, so a term is a
one-sided wall ``max(-a_l . x, 0)^2`` of steepness ``|a_l| = |P^l mu^l|``, which the trace
bound alone does not limit. Unbounded, IPOPT moved a center of LASA Khamesh to 90 times the
data's extent (``|P^l mu^l| = 80``: a Hessian jump of 1.3e4 against ``trace(P^0) = 1``), and
Euler rollouts with the demos' step locked into a 5-cycle across that wall 5.6 mm from the
target (7 of 48 perturbed starts), although V decreases along the continuous flow.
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
        mu_max: float = 1.0,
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
            mu_max: bound on the centers' coordinates, ``|mu^l_d| <= mu_max max_n |x_n|``
                (module docstring: the steepness of a term at the target is ``|P^l mu^l|``);
                ``np.inf``: unbounded, the original method.

        Raises:
            InputError: fewer than 2 moving samples, or ``mu_max`` not > 0.
        """
        if not mu_max > 0:  # np.inf: unbounded (the original method)
            raise InputError(f"WSAQF.fit: mu_max must be > 0 (fraction of the data's largest distance to the target), got {mu_max}")
        x, v = _moving_samples(x, xdot)
        N, D = x.shape
        L = int(n_asym)
        nlp = _Problem(D, L, eps)
        J = nlp.objective(x, v, w)
        if mu0 is None:
            order = np.argsort(np.linalg.norm(x, axis=1))
            mu0 = x[order[((np.arange(1, L + 1) / (L + 1)) * (N - 1)).astype(int)]] if L else np.zeros((0, D))
        p0 = nlp.initial_guess(np.asarray(mu0, float), trace_max)
        bound = float(mu_max) * float(np.linalg.norm(x, axis=1).max())
        lbx, ubx = nlp.bounds(bound)
        solver = ca.nlpsol("wsaqf", "ipopt", {"x": nlp.p, "f": J, "g": nlp.traces()},
                           {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.max_iter": int(max_iter),
                            "ipopt.hessian_approximation": "limited-memory", "ipopt.tol": 1e-8})
        sol = solver(x0=np.clip(p0, lbx, ubx), lbx=lbx, ubx=ubx, lbg=np.r_[1.0, np.zeros(L)], ubg=np.r_[1.0, np.full(L, trace_max)])
        stats = solver.stats()
        status = str(stats.get("return_status", ""))
        popt = np.asarray(sol["x"]).ravel()
        if not np.all(np.isfinite(popt)):
            warnings.warn(f"WSAQF: IPOPT returned non-finite values ({status}); using the quadratic start", ConvergenceWarning, stacklevel=2)
            popt = p0
        elif not stats.get("success", False) and status != "Maximum_Iterations_Exceeded":
            warnings.warn(f"WSAQF: IPOPT stopped with {status}; keeping its last iterate", ConvergenceWarning, stacklevel=2)
        P, mu, violation = nlp.feasible(popt, trace_max)
        out = cls(P, mu)
        Jf = ca.Function("J", [nlp.p], [J])
        out.constraint_violation_, out.status_ = violation, status
        out.objective_, out.objective_init_ = float(Jf(popt)), float(Jf(p0))
        return out


def _moving_samples(x: np.ndarray, xdot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The samples that move and are away from the target, velocities as unit vectors."""
    x = finite_array(x, "x", ndim=2)
    v = finite_array(xdot, "xdot", ndim=2)
    speed = np.linalg.norm(v, axis=1)
    keep = (speed > 1e-9 * max(speed.max(), 1e-300)) & (np.linalg.norm(x, axis=1) > 0)
    if keep.sum() < 2:
        raise InputError("WSAQF.fit: fewer than 2 samples with nonzero velocity away from the target")
    return x[keep], v[keep] / speed[keep, None]


class _Problem:
    """The learning NLP's decision vector: Cholesky factors of ``P^0 .. P^L`` (lower
    triangles, ``P = L L^T + eps I``), then the centers ``mu^1 .. mu^L``."""

    def __init__(self, D: int, L: int, eps: float) -> None:
        self.D, self.L, self.eps = D, L, float(eps)
        self.t = D * (D + 1) // 2
        self.rows, self.cols = np.tril_indices(D)
        self.ps = ca.SX.sym("p", self.t * (L + 1) + L * D)
        self.p = ca.MX.sym("p", self.ps.shape[0])
        self.Ps = [self._P_of(l) for l in range(L + 1)]
        off = self.t * (L + 1)
        self.mus = [self.ps[off + l * D : off + (l + 1) * D] for l in range(L)]

    def _P_of(self, l: int) -> ca.SX:
        Lm = ca.SX.zeros(self.D, self.D)
        for n, (r, c) in enumerate(zip(self.rows, self.cols)):
            Lm[int(r), int(c)] = self.ps[l * self.t + n]
        return Lm @ Lm.T + self.eps * ca.DM.eye(self.D)

    def objective(self, x: np.ndarray, v: np.ndarray, w: float) -> ca.MX:
        """J of the module docstring at the unit velocities ``v`` (N, D)."""
        xs, vs = ca.SX.sym("x", self.D), ca.SX.sym("v", self.D)
        g = 2.0 * self.Ps[0] @ xs
        for Pl, ml in zip(self.Ps[1:], self.mus):
            s = ca.dot(xs, Pl @ (xs - ml))
            g = g + 2.0 * ca.fmax(s, 0.0) * (Pl @ (2.0 * xs - ml))
        psi = ca.dot(g, vs) / ca.sqrt(ca.sumsqr(g) + 1e-12)
        point = ca.Function("point", [self.ps, xs, vs], [(1 + w) / 2 * ca.sign(psi) * psi**2 + (1 - w) / 2 * psi**2])
        return ca.sum2(point.map(x.shape[0], "serial")(self.p, ca.DM(x.T), ca.DM(v.T))) / x.shape[0]

    def traces(self) -> ca.MX:
        return ca.Function("tr", [self.ps], [ca.vertcat(*[ca.trace(P) for P in self.Ps])])(self.p)

    def bounds(self, mu_bound: float) -> tuple[np.ndarray, np.ndarray]:
        """Box bounds: the factors free, the centers' coordinates within ``+-mu_bound``."""
        n_f = self.t * (self.L + 1)
        lb = np.r_[np.full(n_f, -np.inf), np.full(self.L * self.D, -mu_bound)]
        return lb, -lb

    def initial_guess(self, mu0: np.ndarray, trace_max: float) -> np.ndarray:
        """``P^0 = I / D``, ``P^l = min(1, trace_max / D) I / 2``, the centers ``mu0``."""
        D = self.D
        L0 = np.linalg.cholesky(np.eye(D) * (1.0 / D - self.eps))
        Ll = np.eye(D) * np.sqrt(min(1.0, trace_max / D) * 0.5)
        return np.r_[L0[self.rows, self.cols], np.tile(Ll[self.rows, self.cols], self.L), mu0.ravel()]

    def feasible(self, popt: np.ndarray, trace_max: float) -> tuple[np.ndarray, np.ndarray, float]:
        """``(P (L + 1, D, D), mu (L, D), violation)``: an iterate stopped by max_iter may
        violate the (normalization) constraints slightly; it is projected back onto them (any
        positive definite ``P^l`` still gives a valid V)."""
        Pf = ca.Function("P", [self.ps], self.Ps)
        P = np.array([np.asarray(m) for m in Pf(popt)]) if self.L else np.asarray(Pf(popt))[None]
        mu = popt[self.t * (self.L + 1) :].reshape(self.L, self.D)
        tr = np.trace(P, axis1=1, axis2=2)
        violation = float(max(abs(tr[0] - 1.0), *(np.maximum(tr[1:] - trace_max, 0.0)), 0.0))
        P[0] /= tr[0]
        if self.L:
            P[1:] *= np.minimum(1.0, trace_max / tr[1:])[:, None, None]
        return P, mu, violation
