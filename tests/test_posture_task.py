"""PostureTask: Jacobian against finite differences, default target."""

import numpy as np
import pytest
from ik_support import fd_jacobian, random_configuration

import occtrl as oc
from occtrl.exceptions import InputError
from occtrl.ik import PostureTask, RobotState


@pytest.mark.parametrize("name", ["talos", "g1"])
def test_jacobian_matches_finite_differences(name):
    robot = oc.robots.load(name)
    q = random_configuration(robot, np.random.default_rng(4))
    task = PostureTask(robot)
    J, Jfd = fd_jacobian(task, robot, q)
    np.testing.assert_allclose(J, Jfd, atol=1e-6)
    assert task.dim == robot.nv - 6


def test_default_target_is_q0():
    robot = oc.robots.load("talos")
    task = PostureTask(robot)
    st = RobotState(robot)
    st.update(robot.q0)
    np.testing.assert_allclose(task.compute_error(st), 0.0, atol=1e-14)
    with pytest.raises(InputError):
        task.set_target(np.zeros(3))


def test_target_that_is_not_numbers_is_named():
    # issue 15 (catalogue): a string or ragged target gave a raw numpy error
    robot = oc.robots.planar_arm(3)
    for target in ("abc", [[1.0, 2.0], [3.0]], {"a": 1}):
        with pytest.raises(InputError, match="PostureTask: target"):
            PostureTask(robot, target=target)
