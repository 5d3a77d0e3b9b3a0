"""SupportPolygonTask: hull against scipy's ConvexHull, Jacobian against finite differences."""

import numpy as np
import pytest
from ik_support import fd_jacobian
from scipy.spatial import ConvexHull

import occtrl as oc
from occtrl.exceptions import InputError
from occtrl.ik import RobotState, SupportPolygonTask, convex_hull_2d


def test_convex_hull_matches_scipy():
    rng = np.random.default_rng(6)
    for _ in range(20):
        pts = rng.standard_normal((12, 2))
        ours = convex_hull_2d(pts)
        ref = pts[ConvexHull(pts).vertices]  # counter-clockwise too
        assert len(ours) == len(ref)
        k = int(np.argmin(np.linalg.norm(ref - ours[0], axis=1)))
        np.testing.assert_allclose(np.roll(ref, -k, axis=0), ours)


@pytest.mark.parametrize("name", ["talos", "g1"])
def test_jacobian_matches_finite_differences(name):
    robot = oc.robots.load(name)
    q = np.array(robot.q0)
    q[7:] += np.random.default_rng(7).uniform(-0.1, 0.1, robot.nq - 7)
    task = SupportPolygonTask(robot)
    J, Jfd = fd_jacobian(task, robot, q)
    assert task.dim >= 4 and not task.equality
    np.testing.assert_allclose(J, Jfd, atol=1e-6)


def test_standing_com_is_inside_and_single_support_shrinks_polygon():
    robot = oc.robots.load("talos")
    st = RobotState(robot)
    st.update(robot.q0)
    both = SupportPolygonTask(robot)
    assert np.all(both.compute_error(st) < 0)  # half-sitting: CoM between the feet
    assert both.inside(robot.com(robot.q0))
    left = SupportPolygonTask(robot, contacts=["left_foot"])
    e = left.compute_error(st)
    assert left.dim == 4 and e.max() > 0  # CoM is not above the left sole
    with pytest.raises(InputError):
        SupportPolygonTask(robot, contacts=[])
