"""Limits: hard box bounds on the tangent displacement, one class per file."""

from .joint_position_limit import JointPositionLimit
from .joint_velocity_limit import JointVelocityLimit
from .limit import Limit

__all__ = ["JointPositionLimit", "JointVelocityLimit", "Limit"]
