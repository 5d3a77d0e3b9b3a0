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
