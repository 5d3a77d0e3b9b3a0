"""The via-point benchmark of Stulp's dmpbbo, reproduced exactly and vectorized over rollouts.

A DMP of the Kulvicius-2012 type (delayed goal, sigmoid gating, time phase), τ = 0.5 s,
from 1.8 to the attractor 4.0, 10 unnormalized RBF weights per dimension (centres over
phase [0, 1], neighbours intersecting at 0.9), Euler-integrated with dt = 0.01 s over
1.5 τ (76 steps). Cost: ``max(0, |y(0.3 s) - 3.0| - 0.1) + 5e-5 Σ_t ||ÿ_t||² / 76``.
The 2-D variant starts at (1.8, 2.0), ends at (4.0, 3.0) and must pass within 0.1 of
(3, 3) at any time.

The gating of the forcing term is dmpbbo's current one (``SigmoidSystem.for_gating(τ, 0.1)``,
since January 2023: a logistic from 1 with carrying capacity ``1 + D``, ``D = 1e-6``, whose
rate puts it at 0.1 at ``t = τ``); ``gating="2018"`` gives the earlier
``SigmoidSystem(τ, 1, -15, 0.85)`` (0.2455 at ``t = τ``), which changes the optimum
(``J*`` 0.026732 current, 0.026262 earlier).

Because y is linear in the weights θ, the cost is convex: its exact optimum
(:meth:`ViapointTask.optimum`) is found by a convex solve, which checks the rollout too.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import scipy.optimize

from .._validation import check_count, finite_array
from ..exceptions import InputError


class ViapointTask:
    """The dmpbbo via-point task (1-D or 2-D).

    Args:
        n_dims: 1 (via-point at t = 0.3 s) or 2 (closest approach at any time).
        n_basis: RBF weights per dimension.
        gating: "current" (dmpbbo's ``for_gating(τ, 0.1)``) or "2018" (its earlier
            ``SigmoidSystem(τ, 1, -15, 0.85)``).

    Attributes:
        n_params: ``n_basis * n_dims``; ``ts`` (76,) time stamps [s].
    """

    tau = 0.5
    dt = 0.01
    alpha = 20.0  # spring-damper damping; stiffness alpha^2 / 4 (critically damped)
    alpha_goal = 15.0
    gating_at_tau = 0.1  # for_gating(tau, 0.1): the gate is 0.1 at t = tau
    gating_capacity = 1e-6  # D of for_gating: carrying capacity 1 + D
    viapoint_radius = 0.1
    acceleration_weight = 5e-5

    def __init__(self, n_dims: int = 1, n_basis: int = 10, gating: Literal["current", "2018"] = "current") -> None:
        if isinstance(n_dims, (bool, np.bool_)) or n_dims not in (1, 2):
            raise InputError(f"n_dims must be 1 or 2, got {n_dims!r}")
        n_dims = int(n_dims)
        if gating not in ("current", "2018"):
            raise InputError(f"gating must be 'current' or '2018', got {gating!r}")
        n_basis = check_count(n_basis, "n_basis", minimum=2, maximum=10**4)
        self.n_dims, self.n_basis, self.gating_version = n_dims, n_basis, gating
        self.y_init = np.linspace(1.8, 2.0, n_dims)
        self.y_attr = np.linspace(4.0, 3.0, n_dims)
        self.viapoint = np.full(n_dims, 3.0)
        self.viapoint_time = 0.3 if n_dims == 1 else None
        T = int(np.floor(1.5 * self.tau / self.dt)) + 1
        self.ts = np.linspace(0.0, 1.5 * self.tau, T)
        phase = np.minimum(self.ts / self.tau, 1.0)
        c = np.linspace(0.0, 1.0, n_basis)
        w = np.sqrt((c[1] - c[0]) ** 2 / (-8.0 * np.log(0.9)))
        self.psi = np.exp(-0.5 * (phase[:, None] - c[None]) ** 2 / w**2)  # (T, B)
        self.gating = self._gating(self.ts)  # (T,)
        self.goal = self.y_attr + (self.y_init - self.y_attr) * np.exp(-self.alpha_goal * self.ts / self.tau)[:, None]
        self.i_via = int(np.argmax(self.ts >= 0.3)) if self.viapoint_time is not None else None

    def _gating(self, t: np.ndarray) -> np.ndarray:
        """dmpbbo's SigmoidSystem from 1: ``K / (1 + (K - 1) exp(-r t))``, ``K = 1 + exp(r t_infl)``."""
        if self.gating_version == "2018":
            rate, t_infl = -15.0, 0.85 * self.tau
        else:  # for_gating: K = 1 + D, rate such that the gate is gating_at_tau at t = tau
            D = self.gating_capacity
            rate = -np.log(((1.0 + D) / self.gating_at_tau - 1.0) / D) / self.tau
            t_infl = -np.log(1.0 / D) / rate
        K = 1.0 + 1.0 / np.exp(-rate * t_infl)
        return K / (1.0 + (K - 1.0) * np.exp(-rate * t))

    @property
    def n_params(self) -> int:
        return self.n_basis * self.n_dims

    @property
    def T(self) -> int:
        return self.ts.size

    def rollout(self, thetas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions and accelerations of many rollouts at once.

        Args:
            thetas: (N, P) or (P,) weights, dimension-major (``θ[d * B + b]``).

        Returns:
            ``y`` (N, T, D) and ``ydd`` (N, T, D).
        """
        th = np.atleast_2d(finite_array(thetas, "thetas"))
        if th.ndim != 2 or th.shape[1] != self.n_params:
            raise InputError(f"thetas: expected (N, {self.n_params}), got {th.shape}")
        N, D, T = th.shape[0], self.n_dims, self.T
        f = np.einsum("tb,ndb->ntd", self.psi, th.reshape(N, D, self.n_basis)) * self.gating[None, :, None]
        k, d, tau, dt = self.alpha**2 / 4.0, self.alpha, self.tau, self.dt
        y = np.empty((N, T, D))
        z = np.empty((N, T, D))
        zd = np.empty((N, T, D))
        y[:, 0], z[:, 0] = self.y_init, 0.0
        zd[:, 0] = (-k * (y[:, 0] - self.goal[0]) - d * z[:, 0] + f[:, 0]) / tau
        for t in range(1, T):  # Euler, as dmpbbo's analytical_solution integrates the spring
            y[:, t] = y[:, t - 1] + dt * z[:, t - 1] / tau
            z[:, t] = z[:, t - 1] + dt * zd[:, t - 1]
            zd[:, t] = (-k * (y[:, t] - self.goal[t]) - d * z[:, t] + f[:, t]) / tau
        return y, zd / tau

    def step_costs(self, thetas: np.ndarray) -> np.ndarray:
        """Per-time-step costs (N, T), summing to :meth:`cost` (for PI^2)."""
        y, ydd = self.rollout(thetas)
        c = self.acceleration_weight * (ydd**2).sum(axis=2) / self.T
        if self.i_via is not None:
            dist = np.linalg.norm(y[:, self.i_via] - self.viapoint, axis=1)
            c[:, self.i_via] += np.maximum(dist - self.viapoint_radius, 0.0)
        else:
            dists = np.linalg.norm(y - self.viapoint, axis=2)
            i = np.argmin(dists, axis=1)
            c[np.arange(len(i)), i] += np.maximum(dists[np.arange(len(i)), i] - self.viapoint_radius, 0.0)
        return c

    def cost(self, thetas: np.ndarray) -> np.ndarray:
        """Total cost per rollout, shape (N,)."""
        return self.step_costs(thetas).sum(axis=1)

    def __call__(self, theta: np.ndarray) -> float:
        """Cost of one parameter vector (P,) (picklable entry point for executors)."""
        return float(self.cost(theta)[0])

    def optimum(self) -> tuple[np.ndarray, float]:
        """The exact optimum ``(θ*, J*)`` of the convex 1-D cost: the via-point term as an
        epigraph variable makes it a smooth convex QP, solved by SLSQP."""
        P = self.n_params
        # y and ydd are affine in θ: recover the maps from P+1 rollouts
        E = np.vstack([np.zeros(P), np.eye(P)])
        y, ydd = self.rollout(E)
        Ay = (y[1:] - y[0]).reshape(P, -1).T
        by = y[0].ravel()
        Aa = (ydd[1:] - ydd[0]).reshape(P, -1).T
        ba = ydd[0].ravel()
        wq = self.acceleration_weight / self.T
        H = 2 * wq * Aa.T @ Aa
        g = 2 * wq * Aa.T @ ba

        def quad(th: np.ndarray) -> float:
            r = Aa @ th + ba
            return wq * float(r @ r)

        if self.i_via is None:
            raise InputError("optimum() is implemented for the 1-D task (fixed via-point time)")
        row = self.i_via
        a, b0 = Ay[row], by[row]
        # epigraph of max(0, |a θ + b - 3| - r): s >= ±(a θ + b - 3) - r, s >= 0
        cons = [
            {"type": "ineq", "fun": lambda x, sg=sg: x[-1] - (sg * (a @ x[:-1] + b0 - 3.0) - self.viapoint_radius),
             "jac": lambda x, sg=sg: np.append(-sg * a, 1.0)}
            for sg in (1.0, -1.0)
        ] + [{"type": "ineq", "fun": lambda x: x[-1], "jac": lambda x: np.append(np.zeros(P), 1.0)}]
        best = scipy.optimize.minimize(
            lambda x: quad(x[:-1]) + x[-1],
            np.zeros(P + 1),
            jac=lambda x: np.append(H @ x[:-1] + g, 1.0),
            constraints=cons,
            method="SLSQP",
            options={"ftol": 1e-15, "maxiter": 2000},
        )
        theta = best.x[:-1]
        return theta, float(self.cost(theta)[0])
