"""Compensation of the joint damping and dry friction the URDF declares (the plant simulates them)."""

from __future__ import annotations

import numpy as np

from ..exceptions import InputError
from ..robots.robot import Robot


class JointFriction:
    """``τ_c = D v + F_c sat((v + h v̇) / ε)`` on the actuated joints (na,), N·m.

    The URDF's ``<dynamics damping friction>`` (Pinocchio's ``model.damping``,
    ``model.friction``; MuJoCo simulates them as joint damping and ``frictionloss``) are
    not in ``M v̇ + h``: without this term the joints lag and the hand of Talos trails a
    moving reference by centimetres (1 N·m of dry friction on each arm joint), and a
    compliant hand sticks where a push left it. The viscous part is exact; the dry part
    follows the velocity the inverse dynamics is heading for, ``v + h v̇`` over a look-ahead
    ``h`` (the measured velocity alone chatters around rest and, once stuck, never asks
    for the compensation), within a linear band of half-width ``ε``: at rest with no motion
    asked, nothing is added and the friction holds. Measured on Talos drawing the Snake
    with the learned impedance (problem ``hsmm_wbc_talos``, first 3 s of the drawing): hand
    RMS error 3.9 mm with ``h = 50 ms``, 11.9 mm with the inverse dynamics' own model on
    the measured velocity (``InverseDynamics(joint_friction=True)``), 0.5 mm on a plant
    without friction.

    Args:
        robot: the robot (its URDF damping and friction).
        lookahead: ``h``, seconds (>= 0).
        band: ``ε``, rad/s (> 0).
    """

    def __init__(self, robot: Robot, lookahead: float = 0.05, band: float = 0.05) -> None:
        if not (np.isfinite(lookahead) and lookahead >= 0 and np.isfinite(band) and band > 0):
            raise InputError(f"JointFriction: expected lookahead >= 0 s and band > 0 rad/s, got {lookahead!r}, {band!r}")
        m = robot.model
        self.damping = np.array(m.damping[6:], dtype=float)
        self.friction = np.array(m.friction[6:], dtype=float)
        self.lookahead, self.band = float(lookahead), float(band)

    @property
    def active(self) -> bool:
        """Whether the robot declares any damping or friction."""
        return bool(self.damping.any() or self.friction.any())

    def torque(self, v: np.ndarray, dv: np.ndarray) -> np.ndarray:
        """Compensating torques (na,) at velocity ``v`` (nv,) for accelerations ``dv`` (nv,)."""
        va = v[6:]
        return self.damping * va + self.friction * np.clip((va + self.lookahead * dv[6:]) / self.band, -1.0, 1.0)
