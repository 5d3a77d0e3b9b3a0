"""Robot models (Pinocchio) from the example-robot-data package."""

from .joint_friction import JointFriction
from .planar_arm import planar_arm
from .registry import SPECS, load, names, robots_dir
from .robot import COMMON_FRAMES, Robot

__all__ = ["COMMON_FRAMES", "JointFriction", "Robot", "SPECS", "load", "names", "planar_arm", "robots_dir"]
