"""ContactTask: holds the foot where the first step found it; reset re-captures."""

import numpy as np
from ik_support import fd_jacobian, random_configuration

import occtrl as oc
from occtrl.ik import ContactTask, RobotState


def test_jacobian_and_hold():
    robot = oc.robots.load("g1")
    q = random_configuration(robot, np.random.default_rng(5))
    task = ContactTask(robot, "right_foot")
    J, Jfd = fd_jacobian(task, robot, q)  # captures the contact at q
    np.testing.assert_allclose(J, Jfd, atol=1e-6)
    np.testing.assert_allclose(task.target.translation, robot.frame_placement(q, "right_foot").translation)
    task.reset()
    st = RobotState(robot)
    st.update(robot.q0)
    task.prepare(st)
    np.testing.assert_allclose(task.target.translation, robot.frame_placement(robot.q0, "right_foot").translation)
