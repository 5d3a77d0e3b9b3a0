"""Compensation of the joint damping and dry friction the URDF declares (the plant simulates them)."""

from __future__ import annotations

import numpy as np

from ..exceptions import InputError
from ..robots.robot import Robot


class JointFriction:
    """``τ_c = D v + F_c sat((v + dt v̇) / ε)`` on the actuated joints (na,), N·m.

    The URDF's ``<dynamics damping friction>`` (Pinocchio's ``model.damping``,
    ``model.friction``; MuJoCo simulates them as joint damping and ``frictionloss``) are
    not in ``M v̇ + h``: without this term the joints lag and the hand of Talos trails a
    moving reference by centimetres (1 N·m of dry friction on each arm joint). The viscous
    part is exact; the dry part follows the velocity the inverse dynamics is about to
    produce (``v + dt v̇``, not the measured one alone, which chatters around rest) with a
    linear band of half-width ``ε``: at rest with no motion asked, nothing is added and the
    friction holds.

    Args:
        robot: the robot (its URDF damping and friction).
        dt: the plant's time step, seconds.
        band: ``ε``, rad/s (> 0).
    """

    def __init__(self, robot: Robot, dt: float = 1e-3, band: float = 0.05) -> None:
        if not (np.isfinite(dt) and dt > 0 and np.isfinite(band) and band > 0):
            raise InputError(f"JointFriction: expected dt > 0 s and band > 0 rad/s, got {dt!r}, {band!r}")
        m = robot.model
        self.damping = np.array(m.damping[6:], dtype=float)
        self.friction = np.array(m.friction[6:], dtype=float)
        self.dt, self.band = float(dt), float(band)

    @property
    def active(self) -> bool:
        """Whether the robot declares any damping or friction."""
        return bool(self.damping.any() or self.friction.any())

    def torque(self, v: np.ndarray, dv: np.ndarray) -> np.ndarray:
        """Compensating torques (na,) at velocity ``v`` (nv,) for accelerations ``dv`` (nv,)."""
        va = v[6:]
        return self.damping * va + self.friction * np.clip((va + self.dt * dv[6:]) / self.band, -1.0, 1.0)
