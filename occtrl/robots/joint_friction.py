"""The joint damping and dry friction the URDF declares (the plant simulates them): the one
model that the inverse dynamics adds to its nonlinear effects and the physical loop adds
to the torques."""

from __future__ import annotations

import numpy as np

from ..exceptions import InputError
from .robot import Robot

#: the saturations of the dry friction: a linear band (exactly F outside it) or tanh (smooth)
SATURATIONS = ("linear", "tanh")


class JointFriction:
    """``τ_f = D v + F sat((v + h v̇) / ε)`` on the actuated joints (na,), N·m.

    The URDF's ``<dynamics damping friction>`` (Pinocchio's ``model.damping``,
    ``model.friction``; MuJoCo simulates them as joint damping and ``frictionloss``) are
    not in ``M v̇ + h``: without this term the joints lag and the hand of Talos trails a
    moving reference by centimetres (1 N·m of dry friction on each arm joint), and a
    compliant hand sticks where a push left it. The viscous part is exact; the dry part
    follows the velocity the motion is heading for, ``v + h v̇`` over a look-ahead ``h``
    (the measured velocity alone, ``h = 0``, chatters around rest and, once stuck, never
    asks for the compensation), saturated within a band of half-width ``ε``: at rest with
    no motion asked, nothing is added and the friction holds.

    Used twice, configured differently: :class:`~occtrl.loops.PhysicalLoop` adds it to the
    torques with ``h = 50 ms``, ``ε = 0.05`` rad/s, linear (measured on Talos drawing the
    Snake with the learned impedance, problem ``hsmm_wbc_talos``, first 3 s: hand RMS error
    3.9 mm; 11.9 mm with the inverse dynamics' own model on the measured velocity; 0.5 mm
    on a plant without friction); :class:`~occtrl.inverse_dynamics.InverseDynamics` adds it
    to ``h`` with ``h = 0``, tanh over ``friction_velocity`` and the dry part capped at
    half the effort.

    Args:
        robot: the robot (its URDF damping and friction).
        lookahead: ``h``, seconds (>= 0).
        band: ``ε``, rad/s (> 0).
        saturation: ``"linear"`` (``clip(s, -1, 1)``) or ``"tanh"``.
        coulomb_limit: (na,) N·m, the largest dry friction modelled per joint (None: the
            URDF's as it is).

    Raises:
        InputError: a negative look-ahead, a band not > 0, an unknown saturation, a limit
            of the wrong shape.
    """

    def __init__(self, robot: Robot, lookahead: float = 0.05, band: float = 0.05, saturation: str = "linear",
                 coulomb_limit: np.ndarray | None = None) -> None:  # fmt: skip
        if not (np.isfinite(lookahead) and lookahead >= 0 and np.isfinite(band) and band > 0):
            raise InputError(f"JointFriction: expected lookahead >= 0 s and band > 0 rad/s, got {lookahead!r}, {band!r}")
        if saturation not in SATURATIONS:
            raise InputError(f"JointFriction: saturation must be one of {SATURATIONS}, got {saturation!r}")
        m = robot.model
        self.damping = np.array(m.damping[6:] if robot.floating_base else m.damping, dtype=float)
        self.friction = np.array(m.friction[6:] if robot.floating_base else m.friction, dtype=float)
        if coulomb_limit is not None:
            limit = np.asarray(coulomb_limit, dtype=float)
            if limit.shape != self.friction.shape or np.isnan(limit).any():
                raise InputError(f"JointFriction: coulomb_limit must have shape {self.friction.shape}, got {limit.shape}")
            self.friction = np.minimum(self.friction, limit)
        self._offset = robot.nv - self.damping.shape[0]
        self.lookahead, self.band, self.saturation = float(lookahead), float(band), saturation

    @property
    def active(self) -> bool:
        """Whether the robot declares any damping or friction."""
        return bool(self.damping.any() or self.friction.any())

    def torque(self, v: np.ndarray, dv: np.ndarray | None = None) -> np.ndarray:
        """Friction torques (na,) at velocity ``v`` (nv,), heading for accelerations ``dv``
        (nv,; None: the measured velocity alone)."""
        va = v[self._offset :]
        s = va if dv is None or not self.lookahead else va + self.lookahead * dv[self._offset :]
        s = s / self.band
        sat = np.tanh(s) if self.saturation == "tanh" else np.clip(s, -1.0, 1.0)
        return self.damping * va + self.friction * sat
