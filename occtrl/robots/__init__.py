"""Robot models (Pinocchio) from the example-robot-data package."""

from .registry import SPECS, load, names, robots_dir
from .planar_arm import planar_arm
from .robot import COMMON_FRAMES, Robot

__all__ = ["COMMON_FRAMES", "Robot", "SPECS", "load", "names", "planar_arm", "robots_dir"]
