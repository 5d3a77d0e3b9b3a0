"""What a tracking loop records, on either plant."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..sim.trajectory import Trajectory


@dataclass(frozen=True, eq=False)
class LoopRun:
    """A run of a tracking loop (immutable; arrays read-only). Row k is time ``t[k]``.

    Attributes:
        plant: ``"kinematic"`` (q integrated by the IK) or ``"mujoco"`` (physics).
        frames: the driven frames; the task space is their stacked positions (d = 3 per frame).
        t: times (N,), seconds.
        q: configurations (N, nq).
        positions: measured task positions (N, d), metres, world frame.
        velocities: task velocities (N, d), m/s: measured ``J v`` on the physical plant,
            the commanded ones on the kinematic plant (its velocity is what was asked).
        reference: the policy's reference positions at ``t`` (N, d), metres.
        reference_velocity: the reference velocities (N, d), m/s.
        step_times: seconds of the whole-body step (IK or inverse dynamics) per row (N,);
            NaN where none ran (the kinematic run's last row).
        relaxed: per row, whether a level holding a driven task was relaxed (N,).
        status: per row, the whole-body step's status ("solved", "relaxed_hard", "failed" ...).
        realtime_factor: simulated seconds per wall-clock second (controller included).
        trajectory: the plant's recorded :class:`~occtrl.sim.Trajectory` (physical runs).
    """

    plant: str
    frames: tuple[str, ...]
    t: np.ndarray
    q: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    reference: np.ndarray
    reference_velocity: np.ndarray
    step_times: np.ndarray
    relaxed: np.ndarray
    status: tuple[str, ...]
    realtime_factor: float = float("nan")
    trajectory: Trajectory | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        for name in ("t", "q", "positions", "velocities", "reference", "reference_velocity", "step_times", "relaxed"):
            getattr(self, name).setflags(write=False)

    @property
    def fell(self) -> bool:
        """Whether the physical run ended in a fall (never on the kinematic plant)."""
        return self.trajectory is not None and self.trajectory.fell

    @property
    def errors(self) -> np.ndarray:
        """Tracking error per frame (N, k), metres: ``|position - reference|``."""
        e = (self.positions - self.reference).reshape(len(self.t), -1, 3)
        return np.linalg.norm(e, axis=2)

    def window(self, start: float, stop: float = np.inf) -> np.ndarray:
        """Row indices with ``start <= t < stop`` (seconds)."""
        return np.flatnonzero((self.t >= start - 1e-9) & (self.t < stop - 1e-9))

    def __repr__(self) -> str:
        return f"LoopRun({self.plant!r}, frames={list(self.frames)}, rows={len(self.t)}, t_end={self.t[-1]:.3f} s)"
