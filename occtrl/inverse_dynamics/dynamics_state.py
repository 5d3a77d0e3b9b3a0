"""Kinematics and dynamics of one state (q, v): one Pinocchio pass per step, read by every task."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..ik.robot_state import RobotState
from ..robots.robot import Robot


class DynamicsState(RobotState):
    """What the inverse dynamics needs at ``(q, v)``, from one ``computeAllTerms`` pass.

    ``computeAllTerms`` gives the joint-space inertia ``M(q)`` (upper triangle, symmetrized
    here), the nonlinear effects ``h(q, v) = C(q, v) v + g(q)``, the joint Jacobians, the
    joint velocities and their accelerations at zero joint acceleration (so frame drifts
    ``J̇v`` are read, not recomputed), the centre of mass and its Jacobian; the frame
    placements and the centre-of-mass drift (``centerOfMass`` at acceleration level, from
    the same accelerations) complete it. The :class:`~occtrl.ik.RobotState` interface is
    kept, so every task of :mod:`occtrl.ik.tasks` reads its rows from this state.

    Attributes:
        M: (nv, nv) joint-space inertia (kg, kg m, kg m²).
        h: (nv,) nonlinear effects (N, N m).
    """

    def __init__(self, robot: Robot) -> None:
        super().__init__(robot)
        nv = robot.model.nv
        self.M = np.zeros((nv, nv))
        self.h = np.zeros(nv)
        self.v = np.zeros(nv)
        self._frame_jacobians: dict[int, np.ndarray] = {}
        self._iu = np.triu_indices(nv, 1)

    def update(self, q: np.ndarray, v: np.ndarray | None = None) -> None:
        """Recompute everything at ``q`` (nq,) and ``v`` (nv,) (zero when None)."""
        model, data = self.model, self.data
        self.q = q
        self.v = np.zeros(model.nv) if v is None else v
        pin.computeAllTerms(model, data, q, self.v)
        pin.updateFramePlacements(model, data)
        pin.centerOfMass(model, data, pin.KinematicLevel.ACCELERATION, False)  # acom at v̇ = 0, from data.a
        M = self.M
        M[:] = data.M
        iu = self._iu
        M[iu[1], iu[0]] = M[iu]  # data.M holds the upper triangle
        self.h[:] = data.nle
        self._frame_jacobians.clear()
        self.step += 1

    def local_jacobian(self, frame_id: int) -> np.ndarray:
        """Frame Jacobian (6, nv) in LOCAL coordinates [v; w], cached per step."""
        J = self._frame_jacobians.get(frame_id)
        if J is None:
            J = self._frame_jacobians[frame_id] = pin.getFrameJacobian(self.model, self.data, frame_id, pin.LOCAL)
        return J

    def com(self) -> np.ndarray:
        """Centre of mass (3,), metres."""
        return self.data.com[0]

    def com_jacobian(self) -> np.ndarray:
        """Centre-of-mass Jacobian (3, nv)."""
        return self.data.Jcom

    def com_drift(self) -> np.ndarray:
        """Centre-of-mass acceleration at zero joint acceleration ``J̇_com v`` (3,), m/s²."""
        return self.data.acom[0]
