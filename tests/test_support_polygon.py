"""SupportPolygon: hull and inside test against scipy, projection against a QP by SLSQP,
erosion by its definition."""

import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.spatial import ConvexHull, Delaunay

from occtrl.control import SupportPolygon
from occtrl.exceptions import InputError


def cross2(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def random_polygon(rng, k=9):
    return SupportPolygon(rng.standard_normal((k, 2)))


def test_hull_normals_offsets_match_scipy():
    rng = np.random.default_rng(0)
    for _ in range(10):
        pts = rng.standard_normal((12, 3))
        poly = SupportPolygon(pts)
        hull = ConvexHull(pts[:, :2])
        assert poly.n_edges == len(hull.vertices)
        # scipy's equations: n . p + d <= 0 inside, unit outward normals
        ours = np.column_stack([poly.normals, -poly.offsets])
        for row in hull.equations:
            assert np.min(np.abs(ours - row).max(axis=1)) < 1e-12
        assert abs(hull.volume - 0.5 * np.abs(cross2(poly.vertices, np.roll(poly.vertices, -1, axis=0)).sum())) < 1e-12


def test_contains_matches_delaunay_and_distance_signs():
    rng = np.random.default_rng(1)
    poly = random_polygon(rng)
    tri = Delaunay(poly.vertices)
    q = 2.0 * rng.standard_normal((2000, 2))
    np.testing.assert_array_equal(poly.contains(q), tri.find_simplex(q) >= 0)
    np.testing.assert_allclose(poly.distance(poly.vertices), 0.0, atol=1e-12)
    assert poly.contains(poly.centroid)


def test_centroid_is_the_area_centroid():
    rng = np.random.default_rng(2)
    poly = random_polygon(rng)
    tri = Delaunay(poly.vertices)
    S = tri.points[tri.simplices]  # (T, 3, 2)
    area = 0.5 * np.abs(cross2(S[:, 1] - S[:, 0], S[:, 2] - S[:, 0]))
    np.testing.assert_allclose(poly.centroid, (S.mean(axis=1) * area[:, None]).sum(axis=0) / area.sum(), atol=1e-12)


def test_projection_is_the_nearest_point_slsqp():
    rng = np.random.default_rng(3)
    poly = random_polygon(rng)
    for p in 2.5 * rng.standard_normal((20, 2)):
        ref = minimize(lambda y, p=p: ((y - p) ** 2).sum(), poly.centroid, method="SLSQP",
                       constraints=[{"type": "ineq", "fun": lambda y: poly.offsets - poly.normals @ y}], options={"ftol": 1e-14})
        np.testing.assert_allclose(poly.project(p), ref.x, atol=1e-6)


def test_rectangles_and_erosion():
    R = np.stack([np.eye(3), np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])])  # second turned 90 deg
    poly = SupportPolygon.from_rectangles(np.array([[0.0, 0.1, 0.0], [0.0, -0.1, 0.0]]), R, np.array([[0.1, 0.05], [0.1, 0.05]]))
    lo, hi = poly.vertices.min(axis=0), poly.vertices.max(axis=0)
    np.testing.assert_allclose([lo, hi], [[-0.1, -0.2], [0.1, 0.15]], atol=1e-15)
    inner = poly.shrunk(0.02)
    # every vertex of the eroded polygon is exactly the margin away from its two edge lines
    d = inner.vertices @ poly.normals.T - poly.offsets
    np.testing.assert_allclose(np.sort(d, axis=1)[:, -2:], -0.02, atol=1e-12)
    assert np.all(d <= -0.02 + 1e-12)
    rng = np.random.default_rng(4)
    q = rng.uniform(lo, hi, (3000, 2))
    np.testing.assert_array_equal(inner.contains(q), poly.contains(q, margin=0.02))
    assert poly.shrunk(0.0) is poly


def test_bad_input_is_named():
    with pytest.raises(InputError, match="no area"):
        SupportPolygon(np.array([[0, 0], [1, 1], [2, 2.0]]))
    with pytest.raises(InputError, match="points"):
        SupportPolygon(np.array([[0, 0], [1, np.nan], [2, 2.0]]))
    with pytest.raises(InputError, match="leaves no polygon"):
        SupportPolygon(np.array([[0, 0], [1, 0], [0, 1.0]])).shrunk(0.5)
    with pytest.raises(InputError, match="half sizes"):
        SupportPolygon.from_rectangles(np.zeros((1, 3)), np.eye(3)[None], np.array([[0.1, -0.1]]))


def test_hull_of_rectangles_with_rounding_noise():
    """Sole corners through a rotation differ by ~1e-17 m in x: the hull is still the
    rectangle (regression: the noise ordered the back corners and dropped one)."""
    rng = np.random.default_rng(5)
    centers = np.array([[-0.0142, 0.0866, 3e-4], [-0.0142, -0.0835, 0.0]])
    hs = np.array([[0.1056, 0.0621]] * 2)
    for _ in range(50):
        pts = SupportPolygon.from_rectangles(centers, np.stack([np.eye(3)] * 2), hs).vertices
        noisy = np.vstack([pts, pts[::-1]]) + rng.normal(scale=1e-17, size=(8, 2))
        poly = SupportPolygon(noisy)
        assert poly.n_edges == 4
        np.testing.assert_allclose(np.sort(poly.vertices[:, 0]), [-0.1198] * 2 + [0.0914] * 2, atol=1e-12)


def test_convex_hull_of_bad_points_is_a_named_error():
    # issue 15 (catalogue): None/strings gave raw TypeErrors, NaN points a NaN hull
    from occtrl.ik import convex_hull_2d

    for pts in (None, "abc", [], np.array([[0.0, 0.0], [np.nan, 1.0], [1.0, 0.0]]), np.ones((4, 3)), np.empty((0, 2))):
        with pytest.raises(InputError, match="points"):
            convex_hull_2d(pts)
