"""The contact surface of a sole: a rectangle in the foot frame, measured from the foot's
collision geometry."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

#: Collision points within this height (m) of a foot's lowest point make its footprint.
FOOTPRINT_BAND = 0.005


@dataclass(frozen=True)
class SoleGeometry:
    """A sole's contact rectangle in its foot frame (the robot's ``left_foot`` ... frame).

    Attributes:
        name: common name (``"left_foot"``).
        frame: URDF frame name of the foot frame (``"left_sole_link"`` on Talos).
        center: centre of the rectangle in the foot frame (3,), metres; its z is the
            height of the sole plane (about 0 when the foot frame lies on the sole, as on
            Talos; -0.035 m on G1, whose foot frame is the ankle).
        half_size: half length along the frame's x and half width along its y (2,), metres.
        geoms: MuJoCo geom ids whose ground contacts are this sole's.
    """

    name: str
    frame: str
    center: np.ndarray
    half_size: np.ndarray
    geoms: tuple[int, ...]

    def corners(self) -> np.ndarray:
        """The rectangle's corners in the foot frame (4, 3), metres, counter-clockwise seen from above."""
        sx, sy = self.half_size
        return self.center + np.array([[sx, sy, 0.0], [-sx, sy, 0.0], [-sx, -sy, 0.0], [sx, -sy, 0.0]])


def _geom_points(m: mujoco.MjModel, d: mujoco.MjData, g: int) -> np.ndarray:
    """World points bounding geom ``g``: mesh vertices, box corners, a sphere's extreme
    points, the bounding-box corners of other shapes."""
    R, p = d.geom_xmat[g].reshape(3, 3), d.geom_xpos[g]
    kind, size = m.geom_type[g], m.geom_size[g]
    if kind == mujoco.mjtGeom.mjGEOM_MESH:
        mid = m.geom_dataid[g]
        local = m.mesh_vert[m.mesh_vertadr[mid] : m.mesh_vertadr[mid] + m.mesh_vertnum[mid]]
    elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        local = size[0] * np.vstack([np.eye(3), -np.eye(3)])
    else:
        half = {
            mujoco.mjtGeom.mjGEOM_CAPSULE: np.array([size[0], size[0], size[1] + size[0]]),
            mujoco.mjtGeom.mjGEOM_CYLINDER: np.array([size[0], size[0], size[1]]),
        }.get(kind, size[:3])
        local = half * np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    return p + local @ R.T


def footprint(m: mujoco.MjModel, d: mujoco.MjData, foot: tuple[np.ndarray, np.ndarray], geoms: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """Sole rectangle of a foot from its collision geometry.

    The foot frame's z axis is the sole normal. The rectangle is the x-y bounding box of
    the geometry's points within ``FOOTPRINT_BAND`` of the lowest one, at that height.

    Args:
        m, d: a MuJoCo model and data on which ``mj_kinematics`` has run.
        foot: world rotation (3, 3) and position (3,) of the foot frame.
        geoms: the foot's collision geom ids.

    Returns:
        center (3,) and half_size (2,) in the foot frame, metres.
    """
    R, p = foot
    pts = np.vstack([_geom_points(m, d, g) for g in geoms])
    local = (pts - p) @ R
    zmin = local[:, 2].min()
    low = local[local[:, 2] <= zmin + FOOTPRINT_BAND]
    lo, hi = low[:, :2].min(axis=0), low[:, :2].max(axis=0)
    return np.array([*(0.5 * (lo + hi)), zmin]), 0.5 * (hi - lo)
