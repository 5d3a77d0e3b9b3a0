"""Tasks: an error e(q), its Jacobian J = de/dq and its drift J'v, one class per file."""

from .com_task import ComTask
from .contact_task import ContactTask
from .frame_orientation_task import FrameOrientationTask
from .frame_position_task import FramePositionTask
from .frame_task import FrameTask
from .posture_task import PostureTask
from .relative_frame_task import RelativeFrameTask
from .support_polygon_task import SupportPolygonTask, convex_hull_2d
from .task import Task, weight_sqrt

__all__ = [
    "ComTask",
    "ContactTask",
    "FrameOrientationTask",
    "FramePositionTask",
    "FrameTask",
    "PostureTask",
    "RelativeFrameTask",
    "SupportPolygonTask",
    "Task",
    "convex_hull_2d",
    "weight_sqrt",
]
