"""ComTask: Jacobian against finite differences, error against Pinocchio's centre of mass."""

import numpy as np
import pytest
from ik_support import fd_jacobian, random_configuration

import occtrl as oc
from occtrl.exceptions import InputError
from occtrl.ik import ComTask, RobotState


@pytest.mark.parametrize("name", ["talos", "g1"])
@pytest.mark.parametrize("mask", [(1, 1, 1), (1, 1, 0)])
def test_jacobian_matches_finite_differences(name, mask):
    robot = oc.robots.load(name)
    rng = np.random.default_rng(3)
    q = random_configuration(robot, rng)
    task = ComTask(robot, target=robot.com(q) + rng.uniform(-0.1, 0.1, 3), mask=mask)
    J, Jfd = fd_jacobian(task, robot, q)
    np.testing.assert_allclose(J, Jfd, atol=1e-6)


def test_error_is_com_minus_target():
    robot = oc.robots.load("talos")
    target = np.array([0.01, 0.02, 0.8])
    task = ComTask(robot, target=target)
    st = RobotState(robot)
    st.update(robot.q0)
    np.testing.assert_allclose(task.compute_error(st), robot.com(robot.q0) - target, atol=1e-12)
    with pytest.raises(InputError):
        task.set_target([0.0, np.inf, 0.0])
