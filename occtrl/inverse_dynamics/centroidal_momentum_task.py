"""The centroidal angular momentum driven at acceleration level (a momentum-rate task)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import finite_array
from ..exceptions import InputError
from ..ik.robot_state import RobotState
from ..robots.robot import Robot
from .acceleration_task import AccelerationTask


class CentroidalMomentumTask(AccelerationTask):
    """``A_L v̇ = L'_ref - K_d (A_L v - L_ref) - Ȧ_L v``: the centroidal angular momentum
    ``L = A_L v`` (N·m·s, world axes, about the CoM) follows a reference ``(L_ref, L'_ref)``.

    ``A_L`` is the angular part of the centroidal momentum matrix ``A_g`` (Orin & Goswami
    2008; Pinocchio's ``dccrba``: ``h_g = A_g v``, ``ḣ_g = A_g v̇ + Ȧ_g v``), read with its
    drift ``Ȧ_g v`` at the state's ``(q, v)`` from the task's own Pinocchio data. The
    angular momentum has no position to return to (it is not the derivative of a
    configuration): the task is a first-order one, without stiffness; ``K_d`` (1/s) is the
    rate at which a momentum error decays. Rows and right-hand side are divided by
    ``scale`` (kg·m², default the robot's mass times its standing CoM height squared) so
    that they are in rad/s², the units of the orientation and CoM rows they share a level
    with.

    Args:
        robot: the robot (floating base).
        damping: K_d, 1/s (>= 0): scalar or (3,) per world axis.
        axes: which world axes of ``L`` are rows (three 0/1 flags; ``(1, 1, 0)``: the
            horizontal momentum only, the one that moves the centroidal moment pivot).
        scale: row scale, kg·m² (> 0).

    Raises:
        InputError: bad damping, axes or scale.
    """

    def __init__(self, robot: Robot, damping: Any = 10.0, axes: Any = (1, 1, 1), scale: float | None = None) -> None:
        m = np.asarray(axes, dtype=bool).reshape(-1)
        if m.shape != (3,) or not m.any():
            raise InputError(f"CentroidalMomentumTask: axes must be three flags with at least one set; got {axes!r}")
        self.robot, self._axes = robot, 3 + np.flatnonzero(m)  # angular rows of A_g (linear first)
        self._data = robot.model.createData()
        if scale is None:
            mass = pin.computeTotalMass(robot.model)
            scale = mass * float(pin.centerOfMass(robot.model, self._data, robot.q0)[2]) ** 2
        if not (math.isfinite(scale) and scale > 0):
            raise InputError(f"CentroidalMomentumTask: scale must be > 0 kg m^2, got {scale!r}")
        self.scale = float(scale)
        self.name = "CentroidalMomentumTask"
        n = len(self._axes)
        self.velocity, self.acceleration = np.zeros(n), np.zeros(n)
        self.set_gains(0.0, damping)

    @property
    def dim(self) -> int:
        return len(self._axes)

    def set_gains(self, stiffness: Any, damping: Any = None) -> None:
        """Only the damping: a momentum task has no stiffness (``stiffness`` must be 0)."""
        if np.any(np.asarray(stiffness, dtype=float) != 0):
            raise InputError("CentroidalMomentumTask: a momentum has no stiffness; pass stiffness=0 and a damping")
        if damping is None:
            return
        n = self.dim
        kd = finite_array(damping, "CentroidalMomentumTask damping")
        kd = np.full(n, float(kd)) if kd.ndim == 0 else kd.reshape(-1)
        if kd.shape != (n,) or (kd < 0).any():
            raise InputError(f"CentroidalMomentumTask damping: expected a scalar or ({n},) >= 0, got {np.shape(damping)}")
        self.stiffness, self.damping = np.zeros(n), kd

    @property
    def axes(self) -> np.ndarray:
        """The world axes held, (3,) 0/1 flags."""
        f = np.zeros(3, dtype=int)
        f[self._axes - 3] = 1
        return f

    def set_reference(self, target: Any = None, velocity: Any = None, acceleration: Any = None) -> None:
        """``velocity`` = ``L_ref`` (N·m·s) and ``acceleration`` = ``L'_ref`` (N·m) on the held
        axes (None: zero); ``target`` must be None (no position)."""
        if target is not None:
            raise InputError("CentroidalMomentumTask: no target (the momentum is the reference: pass velocity=L_ref)")
        n = self.dim
        self.velocity = np.zeros(n) if velocity is None else self._vector(velocity, "momentum")
        self.acceleration = np.zeros(n) if acceleration is None else self._vector(acceleration, "momentum rate")

    def momentum(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The centroidal angular momentum (3,) at ``(q, v)``, N·m·s (all three axes)."""
        return np.array(pin.computeCentroidalMomentum(self.robot.model, self._data, q, v).angular)

    def rows(self, state: RobotState) -> tuple[np.ndarray, np.ndarray, float]:
        """``(A_L / s, (L'_ref - K_d (L - L_ref) - Ȧ_L v) / s, |L - L_ref|)`` at ``state``."""
        if state.v is None:
            raise InputError("CentroidalMomentumTask: needs the state's velocity")
        pin.dccrba(self.robot.model, self._data, state.q, state.v)
        ax = self._axes
        A = self._data.Ag[ax]
        err = A @ state.v - self.velocity
        b = self.acceleration - self.damping * err - (self._data.dAg[ax] @ state.v)
        return A / self.scale, b / self.scale, float(math.sqrt(err @ err))

    def __repr__(self) -> str:
        return f"{self.name}(dim={self.dim}, axes={self.axes.tolist()}, scale={self.scale:.3g} kg m^2)"
