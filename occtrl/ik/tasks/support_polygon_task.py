"""Inequality keeping the ground projection of the centre of mass inside the support polygon."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ...exceptions import InputError
from ...robots.robot import Robot
from ..robot_state import RobotState
from .task import Task


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """z of (a - o) x (b - o): > 0 for a left (counter-clockwise) turn o -> a -> b."""
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def convex_hull_2d(points: np.ndarray, turn_tol: float = 1e-10) -> np.ndarray:
    """Vertices (H, 2) of the convex hull of ``points`` (N, 2), counter-clockwise.

    Andrew's monotone chain, exact (any strict left turn is kept, so points whose x differ
    by round-off only are still chained correctly), then the vertices whose turn is below
    ``turn_tol`` (m^2: a corner 1 nm off a 10 cm edge, or 1e-8 rad out of line) are dropped
    one by one, so that the number of edges does not flicker with round-off motion of the feet.
    """
    pts = points[np.lexsort((points[:, 1], points[:, 0]))]

    def half(seq: np.ndarray) -> list[np.ndarray]:
        out: list[np.ndarray] = []
        for p in seq:
            while len(out) >= 2 and _cross(out[-2], out[-1], p) <= 0.0:
                out.pop()
            out.append(p)
        return out

    hull = half(pts)[:-1] + half(pts[::-1])[:-1]
    dropped = True
    while dropped and len(hull) > 3:
        dropped = False
        for i in range(len(hull)):
            if _cross(hull[i - 1], hull[i], hull[(i + 1) % len(hull)]) <= turn_tol:
                del hull[i]
                dropped = True
                break
    return np.array(hull)


class SupportPolygonTask(Task):
    """Keep the centre of mass's ground projection inside the support polygon.

    The polygon is the convex hull of the sole rectangles of the frames in contact, at
    least ``margin`` metres inside. Each hull edge (outward normal n, vertex p) gives one
    inequality ``g = n . (c_xy - p_xy) + margin <= 0``, with Jacobian ``n^T J_com,xy``.
    The hull is recomputed when the contacts change or a contact frame moves by more
    than 0.1 mm; the number of rows (``dim``) is the number of hull edges.

    Args:
        robot: the robot.
        contacts: frames in contact (common or URDF names), e.g. both feet.
        foot_size: (length, width) of a sole rectangle in metres, centred on the frame,
            length along the frame's x axis.
        margin: distance kept from the polygon's edges (m).
        gain: fraction of the remaining distance the CoM may cover per step, in (0, 1].
    """

    equality = False

    def __init__(self, robot: Robot, contacts: Sequence[str] = ("left_foot", "right_foot"),
                 foot_size: tuple[float, float] = (0.20, 0.10), margin: float = 0.01, gain: float = 1.0) -> None:
        super().__init__(1.0, gain)
        self.robot = robot
        length, width = (float(v) for v in foot_size)
        if length <= 0 or width <= 0:
            raise InputError(f"SupportPolygonTask: foot_size must be positive, got {foot_size}")
        if margin < 0 or 2 * margin >= min(length, width):
            raise InputError(f"SupportPolygonTask: margin {margin} m must be >= 0 and leave a polygon")
        self._corners = 0.5 * np.array(
            [[length, width, 0], [length, -width, 0], [-length, width, 0], [-length, -width, 0]])
        self.margin = float(margin)
        self.set_contacts(contacts)

    def set_contacts(self, contacts: Sequence[str]) -> None:
        """Frames in contact (at least one)."""
        if isinstance(contacts, str) or len(contacts) == 0:
            raise InputError("SupportPolygonTask: contacts must be a non-empty list of frame names")
        self.contacts = list(contacts)
        self.contact_ids = [self.robot.frame_id(c) for c in contacts]
        self._anchor: np.ndarray | None = None  # contact positions the hull was built at
        self.normals = np.zeros((0, 2))
        self.offsets = np.zeros(0)
        self._vertices = np.zeros((0, 2))

    @property
    def dim(self) -> int:
        return int(self.offsets.size)  # 0 until the first step builds the hull

    @property
    def vertices(self) -> np.ndarray:
        """Hull vertices (H, 2) of the last step, counter-clockwise (m)."""
        return self._vertices

    def prepare(self, state: RobotState) -> None:
        pos = np.array([state.placement(i).translation for i in self.contact_ids])
        if self._anchor is not None and np.abs(pos - self._anchor).max() < 1e-4:
            return
        pts = np.vstack([state.placement(i).act(c) for i in self.contact_ids for c in self._corners])[:, :2]
        V = convex_hull_2d(pts)
        E = np.roll(V, -1, axis=0) - V
        n = np.column_stack([E[:, 1], -E[:, 0]])  # outward for a counter-clockwise polygon
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        self.normals, self.offsets = n, np.einsum("ij,ij->i", n, V)
        self._vertices = V
        self._anchor = pos

    def compute_error(self, state: RobotState) -> np.ndarray:
        self.prepare(state)
        return self.normals @ state.com()[:2] - self.offsets + self.margin

    def compute_jacobian(self, state: RobotState) -> np.ndarray:
        self.prepare(state)
        return self.normals @ state.com_jacobian()[:2]

    def compute_drift(self, state: RobotState) -> np.ndarray:
        self.prepare(state)
        return self.normals @ state.com_drift()[:2]

    def inside(self, com: np.ndarray, tol: float = 0.0) -> bool:
        """True when the ground projection of ``com`` (3,) keeps the margin (within ``tol`` m)."""
        return bool(np.all(self.normals @ np.asarray(com)[:2] - self.offsets + self.margin <= tol))
