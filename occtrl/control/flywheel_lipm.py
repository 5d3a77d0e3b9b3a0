"""The LIPM plus flywheel: the centroidal angular momentum as a bounded reserve (hip strategy).

A change of the centroidal angular momentum ``L`` (N·m·s, world axes, about the CoM) moves
the point the ground reaction's line passes through from the centre of pressure ``p`` to the
centroidal moment pivot ``r`` (Popovic, Goswami & Herr, IJRR 2005); with the CoM at constant
height (Pratt et al., Humanoids 2006, "linear inverted pendulum plus flywheel")::

    c'' = omega^2 (c - r),   r = p + lambda',   lambda = [L_y, -L_x] / (m g)        (LIPM+flywheel)

``lambda`` (m·s) is the angular momentum in CMP units: its rate is the CMP-CoP offset. The
upper body is a flywheel of bounded rate (hip torques), bounded momentum and bounded
excursion ``phi = int lambda dt`` (m·s^2; ``m g phi = I theta`` for a body of inertia ``I``
turned by ``theta``). A torso push injects momentum (``lambda(0) != 0``) that the ground
must take back sooner or later: the model knows what a LIPM ignores.

State ``x = [c (2), c' (2), lambda (2), phi (2)]`` (m, m/s, m·s, m·s^2), input
``u = [p (2), delta (2)]`` with ``delta = lambda'`` (m), exact under a zero-order hold.
"""

from __future__ import annotations

import math

import numpy as np

from ..exceptions import InputError
from .lipm import GRAVITY, LIPM


class FlywheelLIPM(LIPM):
    """LIPM plus flywheel on both horizontal axes.

    Args:
        height: CoM height ``z_c`` (m).
        mass: total mass (kg), to convert momentum to CMP units.
        momentum_limit: largest |L| per horizontal axis the upper body may hold, N·m·s.
        torque_limit: largest |L'| per axis, N·m.
        angle_limit: largest |int L dt| per axis, N·m·s^2 (inertia x angle, kg·m^2·rad).
        gravity: m/s^2.

    Attributes:
        limits: ``(lambda_max, delta_max, phi_max)`` in the model's units (m·s, m, m·s^2).
    """

    n = 8  # [c, c', lambda, phi]
    m = 4  # [p, delta]

    def __init__(self, height: float, mass: float, momentum_limit: float, torque_limit: float, angle_limit: float, gravity: float = GRAVITY) -> None:
        super().__init__(height, gravity)
        values = dict(mass=mass, momentum_limit=momentum_limit, torque_limit=torque_limit, angle_limit=angle_limit)
        for name, v in values.items():
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"FlywheelLIPM {name}: expected a finite number > 0, got {v!r}")
        self.mass = float(mass)
        mg = self.mass * self.gravity
        self.limits = (momentum_limit / mg, torque_limit / mg, angle_limit / mg)

    def matrices(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Exact zero-order hold of (p, delta) over ``dt``: the CoM sees the CMP ``p + delta``
        (the LIPM's columns), ``lambda += dt delta``, ``phi += dt lambda + dt^2/2 delta``.

        Returns:
            A (8, 8), B (8, 4).
        """
        A4, B4 = super().matrices(dt)
        I2 = np.eye(2)
        A, B = np.zeros((8, 8)), np.zeros((8, 4))
        A[:4, :4], B[:4, :2], B[:4, 2:] = A4, B4, B4
        A[4:6, 4:6] = A[6:8, 6:8] = I2
        A[6:8, 4:6] = dt * I2
        B[4:6, 2:] = dt * I2
        B[6:8, 2:] = 0.5 * dt * dt * I2
        return A, B

    def capture_point(self, x: np.ndarray) -> np.ndarray:
        """``xi = c + c' / omega`` (..., 2) of states (..., 8) (or CoM states (..., 4)), m."""
        x = np.asarray(x, dtype=float)
        if x.shape[-1] not in (4, 8):
            raise InputError(f"FlywheelLIPM state: expected (..., 8) = [c, c', lambda, phi], got {x.shape}")
        return x[..., :2] + x[..., 2:4] / self.omega

    def flow(self, x: np.ndarray, u: np.ndarray, tau: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """CoM position, velocity, acceleration ``tau`` s after ``x`` (8,) under ``u`` (4,)
        held: the LIPM's flow about the CMP ``p + delta``."""
        x, u = np.asarray(x, dtype=float), np.asarray(u, dtype=float)
        return super().flow(x[:4], u[:2] + u[2:4], tau)

    def to_lambda(self, L: np.ndarray) -> np.ndarray:
        """Centroidal angular momentum ``L`` (..., 3) or its horizontal part (..., 2) (N·m·s,
        world) in CMP units ``lambda = [L_y, -L_x] / (m g)`` (..., 2), m·s."""
        L = np.asarray(L, dtype=float)
        return np.stack([L[..., 1], -L[..., 0]], axis=-1) / (self.mass * self.gravity)

    def to_momentum(self, lam: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`to_lambda`: ``[L_x, L_y]`` (..., 2), N·m·s."""
        lam = np.asarray(lam, dtype=float) * (self.mass * self.gravity)
        return np.stack([-lam[..., 1], lam[..., 0]], axis=-1)

    def __repr__(self) -> str:
        lm, dm, pm = self.limits
        return f"FlywheelLIPM(height={self.height:.4f} m, omega={self.omega:.4f} 1/s, |lambda| <= {lm:.4g} m s, |delta| <= {dm:.4g} m, |phi| <= {pm:.4g} m s^2)"
