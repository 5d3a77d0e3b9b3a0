"""A planar serial arm built in code (no URDF): the small plant of the ILC examples."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .._validation import check_count, check_real
from .robot import Robot


def planar_arm(n_links: int = 2, length: float = 0.5, mass: float = 1.0) -> Robot:
    """An ``n_links`` arm of revolute joints about z, moving in the horizontal x-y plane
    (no gravity torque), links of ``length`` m and ``mass`` kg (uniform rods).

    Frames: ``"tool"`` at the tip (common names ``right_hand`` and ``base``).
    """
    n_links = check_count(n_links, "planar_arm: n_links", maximum=1000)
    length = check_real(length, "planar_arm: length", strict=True, unit="m", maximum=1e6)
    mass = check_real(mass, "planar_arm: mass", strict=True, unit="kg", maximum=1e12)
    model = pin.Model()
    parent = 0
    inertia = pin.Inertia(mass, np.array([length / 2, 0.0, 0.0]), np.diag([1e-4, mass * length**2 / 12, mass * length**2 / 12]))
    for i in range(n_links):
        placement = pin.SE3(np.eye(3), np.array([length if i else 0.0, 0.0, 0.0]))
        jid = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i + 1}")
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        model.addFrame(pin.Frame(f"link{i + 1}", jid, 0, pin.SE3.Identity(), pin.FrameType.BODY))
        parent = jid
    model.addFrame(pin.Frame("tool", parent, 0, pin.SE3(np.eye(3), np.array([length, 0.0, 0.0])), pin.FrameType.OP_FRAME))
    model.addFrame(pin.Frame("base_frame", 0, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    model.lowerPositionLimit[:] = -np.pi
    model.upperPositionLimit[:] = np.pi
    model.velocityLimit[:] = 10.0
    model.effortLimit[:] = 50.0
    return Robot(f"planar_arm_{n_links}", model, np.zeros(n_links), {"right_hand": "tool", "base": "base_frame"})
