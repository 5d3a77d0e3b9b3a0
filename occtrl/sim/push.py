"""An external push: a constant wrench on a robot frame over a time window."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._validation import finite_vector
from ..exceptions import InputError


@dataclass(frozen=True)
class Push:
    """A constant force (and torque) on a frame of the robot during ``[start, start + duration)``.

    The plant applies it over ``n = max(1, round(duration / dt))`` whole steps from step
    ``round(start / dt)``, with force ``impulse / (n dt)``: the delivered impulse is exact
    whatever the rounding of the window.

    Args:
        frame: robot frame the force acts at (common name ``"torso"`` or a URDF frame);
            the force is applied at the frame's origin.
        impulse: linear impulse (3,), N·s, world frame.
        duration: seconds (> 0).
        start: plant time in seconds at which it begins (>= 0).
        angular_impulse: angular impulse (3,), N·m·s, world frame.
    """

    frame: str
    impulse: np.ndarray
    duration: float
    start: float
    angular_impulse: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "impulse", finite_vector(self.impulse, 3, "Push impulse"))
        object.__setattr__(self, "angular_impulse", finite_vector(self.angular_impulse, 3, "Push angular_impulse"))
        if not (np.isfinite(self.duration) and self.duration > 0):
            raise InputError(f"Push duration: expected a positive number of seconds, got {self.duration!r}")
        if not (np.isfinite(self.start) and self.start >= 0):
            raise InputError(f"Push start: expected a time >= 0 s, got {self.start!r}")

    def steps(self, dt: float) -> tuple[int, int]:
        """First step index and number of steps at time step ``dt``."""
        return int(round(self.start / dt)), max(1, int(round(self.duration / dt)))

    def wrench(self, dt: float) -> np.ndarray:
        """Force and torque (6,) applied at each of its steps, N and N·m, world frame."""
        n = self.steps(dt)[1]
        return np.concatenate([self.impulse, self.angular_impulse]) / (n * dt)

    def active(self, step: int, dt: float) -> bool:
        """Whether it acts during step ``step``."""
        k0, n = self.steps(dt)
        return k0 <= step < k0 + n
