"""How a push on a frame moves it: the operational-space inverse inertia with the soles held."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ..robots.robot import Robot


def contact_inverse_inertia(robot: Robot, q: np.ndarray, frame: str, contacts: Sequence[str] = ("left_foot", "right_foot")) -> np.ndarray:
    """``Λ_c⁻¹ = J P M⁻¹ Jᵀ`` (3, 3), m/(N·s²): the acceleration of ``frame``'s origin per
    newton of force on it, the ``contacts`` held rigid (``P M⁻¹ = M⁻¹ - M⁻¹ J_cᵀ (J_c M⁻¹
    J_cᵀ)⁻¹ J_c M⁻¹``), at rest. An impulse ``I`` on the frame changes its velocity by
    ``Λ_c⁻¹ I`` before any controller reacts: what a push does depends on the direction
    through the body's inertia as well as through the controller's stiffness.

    Args:
        robot: the robot; q: its configuration (nq,); frame: the pushed frame;
        contacts: frames held fixed (6-D each).
    """
    model, data = robot.model, robot.model.createData()
    Minv = pin.computeMinverse(model, data, q)
    Minv = np.triu(Minv) + np.triu(Minv, 1).T  # (the upper triangle is filled)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    J = pin.getFrameJacobian(model, data, robot.frame_id(frame), pin.LOCAL_WORLD_ALIGNED)[:3]
    if contacts:
        Jc = np.vstack([pin.getFrameJacobian(model, data, robot.frame_id(c), pin.LOCAL) for c in contacts])
        G = Jc @ Minv
        Minv = Minv - G.T @ np.linalg.solve(G @ Jc.T, G)
    return J @ Minv @ J.T
