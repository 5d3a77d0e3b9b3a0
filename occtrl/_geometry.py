"""Plane geometry shared by the IK (support polygon task) and the balance controllers."""

from __future__ import annotations

import numpy as np

from ._validation import finite_array
from .exceptions import InputError


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """z of (a - o) x (b - o): > 0 for a left (counter-clockwise) turn o -> a -> b."""
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def convex_hull_2d(points: np.ndarray, turn_tol: float = 1e-10) -> np.ndarray:
    """Vertices (H, 2) of the convex hull of ``points`` (N, 2), counter-clockwise.

    Andrew's monotone chain, exact (any strict left turn is kept, so points whose x differ
    by round-off only are still chained correctly), then the vertices whose turn is below
    ``turn_tol`` (m^2: a corner 1 nm off a 10 cm edge, or 1e-8 rad out of line) are dropped
    one by one, so that the number of edges does not flicker with round-off motion of the feet.

    Raises:
        InputError: ``points`` not a finite (N, 2) array with N >= 1.
    """
    points = finite_array(points, "convex_hull_2d: points", ndim=2)
    if points.shape[0] == 0 or points.shape[1] != 2:
        raise InputError(f"convex_hull_2d: points: expected shape (N, 2) with N >= 1, got {points.shape}")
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
