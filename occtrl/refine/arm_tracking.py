"""A repeated tracking task on a simulated arm with unmodelled friction: the plant of the
ILC and repetitive-control problems.

The arm is simulated with Pinocchio's forward dynamics (ABA) and semi-implicit Euler;
the controller knows the rigid-body model but not the friction
``τ_f = b q̇ + c tanh(q̇ / v_s)`` (viscous and Coulomb), nor an optional periodic torque
disturbance. Feedback is computed-torque PD (``M(q)(K_p e + K_d ė)`` on top of the
inverse-dynamics feedforward), and learning adds a feedforward torque per step.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..robots import planar_arm


@dataclass
class ArmTracking:
    """Tracking of ``q_d(t)`` by a 2-link planar arm.

    Args:
        dt: simulation and control step (s).
        viscous: b (N m s / rad); coulomb: c (N m); v_s: Coulomb smoothing (rad/s).
        kp, kd: feedback gains (1/s^2, 1/s) of the computed-torque PD.
        disturbance: optional ``d(t) -> (2,)`` torque (N m) added to the plant.
    """

    dt: float = 0.002
    viscous: float = 1.5
    coulomb: float = 0.8
    v_s: float = 0.01
    kp: float = 100.0
    kd: float = 20.0
    disturbance: Callable[[float], np.ndarray] | None = None

    def __post_init__(self) -> None:
        self.robot = planar_arm(2)
        self.model, self.data = self.robot.model, self.robot.data

    def reference(self, T: int, period: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A smooth periodic joint reference (T, 2) and its derivatives (rad, rad/s, rad/s^2)."""
        t = np.arange(T) * self.dt
        w = 2 * np.pi / period
        q = np.stack([0.8 * np.sin(w * t) * (1 - np.cos(w * t)) / 2, 0.6 * (1 - np.cos(w * t)) / 2], axis=1)
        dq = np.stack([0.4 * w * (np.cos(w * t) - np.cos(2 * w * t)), 0.3 * w * np.sin(w * t)], axis=1)
        ddq = np.stack([0.4 * w**2 * (-np.sin(w * t) + 2 * np.sin(2 * w * t)), 0.3 * w**2 * np.cos(w * t)], axis=1)
        return q, dq, ddq

    def friction(self, v: np.ndarray) -> np.ndarray:
        """Unmodelled friction torque (N m)."""
        return self.viscous * v + self.coulomb * np.tanh(v / self.v_s)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        M = pin.crba(self.model, self.data, q)
        return np.triu(M) + np.triu(M, 1).T

    def run(
        self,
        qd: np.ndarray,
        vd: np.ndarray,
        ad: np.ndarray,
        feedforward: np.ndarray | Callable[[int, np.ndarray], np.ndarray] | None = None,
        observe: Callable[[int, np.ndarray], None] | None = None,
    ) -> np.ndarray:
        """Track the reference from its first state; returns the error ``q_d - q`` (T, 2).

        Args:
            feedforward: a learned torque per step (T, 2), or a callable ``(k, e_k) -> (2,)``
                queried online (repetitive control).
            observe: called with ``(k, e_k)`` after each step (online learning).
        """
        T = qd.shape[0]
        q, v = qd[0].copy(), vd[0].copy()
        err = np.empty((T, 2))
        m, d, dt = self.model, self.data, self.dt
        for k in range(T):
            e = qd[k] - q
            err[k] = e
            if observe is not None:
                observe(k, e)
            fb = self.mass_matrix(q) @ (self.kp * e + self.kd * (vd[k] - v))
            tau = pin.rnea(m, d, qd[k], vd[k], ad[k]) + fb
            if callable(feedforward):
                tau = tau + feedforward(k, e)
            elif feedforward is not None:
                tau = tau + feedforward[k]
            tau_plant = tau - self.friction(v)
            if self.disturbance is not None:
                tau_plant = tau_plant + self.disturbance(k * dt)
            a = pin.aba(m, d, q, v, tau_plant)
            v = v + dt * a
            q = q + dt * v
        return err

    def markov(self, q: np.ndarray) -> np.ndarray:
        """First Markov parameter from a feedforward torque at step t to the position error
        at t + 1 for this integrator, ``-dt^2 M(q)^-1`` (for eq. 69); the sign is folded into
        the error ``q_d - q``, so the ILC sees ``+dt^2 M^-1``."""
        return self.dt**2 * np.linalg.inv(self.mass_matrix(q))
