"""The support polygon: where the centre of pressure of the ground reaction can be.

With flat feet on level ground the centre of pressure (CoP) of the total ground wrench lies
in the convex hull of the contact surfaces (Kajita et al., "Biped walking pattern generation
by using preview control of zero-moment point", ICRA 2003). The polygon is given as data
(corner points in the world frame, e.g. the sole rectangles of the plant) and kept both as
vertices and as half-planes ``H p <= h``, the rows a QP needs.
"""

from __future__ import annotations

import numpy as np

from .._geometry import convex_hull_2d
from .._validation import finite_array
from ..exceptions import InputError


class SupportPolygon:
    """A convex polygon in the ground plane, ``{p : H p <= h}``.

    Args:
        points: points (K, 2) or (K, 3) in metres, world frame (z ignored): the polygon is
            their convex hull, e.g. the corners of every sole in contact.

    Attributes:
        vertices: hull vertices (V, 2), counter-clockwise, metres.
        normals: outward unit normals (V, 2) of the edges (edge i runs from vertex i to i + 1).
        offsets: (V,) ``normals[i] . p <= offsets[i]`` inside, metres.

    Raises:
        InputError: non-finite points, or points whose hull has no area (fewer than three
            non-collinear points).
    """

    def __init__(self, points: np.ndarray) -> None:
        pts = finite_array(points, "SupportPolygon points", ndim=2)
        if pts.shape[1] not in (2, 3) or pts.shape[0] < 3:
            raise InputError(f"SupportPolygon points: expected (K >= 3, 2 or 3), got {pts.shape}")
        V = convex_hull_2d(pts[:, :2])
        if len(V) < 3 or _area(V) < 1e-12:
            raise InputError("SupportPolygon points: their convex hull has no area (collinear or repeated points)")
        E = np.roll(V, -1, axis=0) - V
        n = np.column_stack([E[:, 1], -E[:, 0]])  # outward for a counter-clockwise polygon
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        self.vertices, self.normals, self.offsets = V, n, np.einsum("ij,ij->i", n, V)
        for a in (self.vertices, self.normals, self.offsets):
            a.setflags(write=False)

    @classmethod
    def from_rectangles(cls, centers: np.ndarray, rotations: np.ndarray, half_sizes: np.ndarray) -> SupportPolygon:
        """The hull of rectangles (soles): centre (R, 3), rotation (R, 3, 3) of each
        rectangle's frame (its x-y plane holds the rectangle), half sizes (R, 2), metres."""
        c = finite_array(centers, "rectangle centers", ndim=2)
        Rm = finite_array(rotations, "rectangle rotations", ndim=3)
        hs = finite_array(half_sizes, "rectangle half sizes", ndim=2)
        if c.shape[1] != 3 or Rm.shape != (len(c), 3, 3) or hs.shape != (len(c), 2):
            raise InputError(f"from_rectangles: expected centers (R, 3), rotations (R, 3, 3), half sizes (R, 2); got {c.shape}, {Rm.shape}, {hs.shape}")
        if not (hs > 0).all():
            raise InputError(f"from_rectangles: half sizes must be positive, got {hs.tolist()}")
        signs = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float)
        local = np.concatenate([signs[None] * hs[:, None], np.zeros((len(c), 4, 1))], axis=2)  # (R, 4, 3)
        return cls((c[:, None] + np.einsum("rij,rkj->rki", Rm, local)).reshape(-1, 3))

    @property
    def n_edges(self) -> int:
        """Number of edges (= of half-plane rows)."""
        return len(self.offsets)

    @property
    def centroid(self) -> np.ndarray:
        """Area centroid (2,), metres."""
        V, W = self.vertices, np.roll(self.vertices, -1, axis=0)
        cross = V[:, 0] * W[:, 1] - W[:, 0] * V[:, 1]
        return ((V + W) * cross[:, None]).sum(axis=0) / (3.0 * cross.sum())

    def distance(self, p: np.ndarray) -> np.ndarray:
        """Signed distance margin of points ``p`` (..., 2): ``max_i (n_i . p - h_i)``, m.

        Negative inside (minus the distance to the nearest edge line), zero on the boundary,
        positive outside (a lower bound of the Euclidean distance to the polygon, exact
        where the nearest boundary point is on an edge, not a vertex).
        """
        p = np.asarray(p, dtype=float)[..., :2]
        return (p @ self.normals.T - self.offsets).max(axis=-1)

    def contains(self, p: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Whether points ``p`` (..., 2) are inside, at least ``margin`` m from every edge line."""
        return self.distance(p) <= -margin

    def project(self, p: np.ndarray) -> np.ndarray:
        """The point of the polygon nearest to ``p`` (2,) (``p`` itself when inside), m."""
        p = np.asarray(p, dtype=float)[:2]
        if self.distance(p) <= 0:
            return p.copy()
        V = self.vertices
        E = np.roll(V, -1, axis=0) - V
        s = np.clip(np.einsum("ij,ij->i", p - V, E) / np.einsum("ij,ij->i", E, E), 0.0, 1.0)
        Y = V + s[:, None] * E  # nearest point of each edge segment
        return Y[np.argmin(((Y - p) ** 2).sum(axis=1))]

    def shrunk(self, margin: float) -> SupportPolygon:
        """The polygon with every edge moved ``margin`` m inwards (Minkowski erosion).

        Raises:
            InputError: when the margin leaves no polygon.
        """
        if not (np.isfinite(margin) and margin >= 0):
            raise InputError(f"SupportPolygon margin: expected >= 0 m, got {margin!r}")
        if margin == 0:
            return self
        # vertex i is the intersection of edges i-1 and i moved inwards
        n, h = self.normals, self.offsets - margin
        n0, h0 = np.roll(n, 1, axis=0), np.roll(h, 1)
        det = n0[:, 0] * n[:, 1] - n0[:, 1] * n[:, 0]
        V = np.column_stack([(h0 * n[:, 1] - h * n0[:, 1]) / det, (n0[:, 0] * h - n[:, 0] * h0) / det])
        try:
            inner = SupportPolygon(V)
        except InputError:
            raise InputError(f"SupportPolygon: a margin of {margin} m leaves no polygon") from None
        if inner.n_edges != self.n_edges or not np.all(self.contains(V, margin - 1e-9)):
            raise InputError(f"SupportPolygon: a margin of {margin} m leaves no polygon (an edge vanishes)")
        return inner

    def __repr__(self) -> str:
        lo, hi = self.vertices.min(axis=0), self.vertices.max(axis=0)
        return f"SupportPolygon({self.n_edges} edges, x in [{lo[0]:.3f}, {hi[0]:.3f}] m, y in [{lo[1]:.3f}, {hi[1]:.3f}] m)"


def _area(V: np.ndarray) -> float:
    W = np.roll(V, -1, axis=0)
    return 0.5 * float((V[:, 0] * W[:, 1] - W[:, 0] * V[:, 1]).sum())
