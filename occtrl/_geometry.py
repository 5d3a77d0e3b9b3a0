"""Plane geometry shared by the IK (support polygon task) and the balance controllers."""

from __future__ import annotations

import numpy as np


def convex_hull_2d(points: np.ndarray) -> np.ndarray:
    """Vertices (H, 2) of the convex hull of ``points`` (N, 2), counter-clockwise
    (Andrew's monotone chain; collinear points dropped).

    Abscissae equal to within ``1e-12`` of the points' scale count as equal in the
    lexicographic order the chain needs: sole corners computed through rotations differ by
    rounding (1e-17 m), and ordering them by that noise instead of by ordinate drops a true
    vertex and keeps collinear ones.
    """
    scale = max(1.0, float(np.abs(points).max(initial=0.0)))
    tol = 1e-12 * scale
    order = np.argsort(points[:, 0], kind="stable")
    key = np.empty(len(points), dtype=int)
    key[order] = np.cumsum(np.r_[0, np.diff(points[order, 0]) > tol])  # runs of equal abscissae
    pts = points[np.lexsort((points[:, 1], key))]

    def half(seq: np.ndarray) -> list[np.ndarray]:
        out: list[np.ndarray] = []
        for p in seq:
            while len(out) >= 2:
                a, b = out[-2], out[-1]
                if (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) > tol * scale:
                    break
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])
