"""RelativeFrameTask (bimanual): Jacobian against finite differences, invariance."""

import numpy as np
import pinocchio as pin
import pytest
from ik_support import fd_jacobian, random_configuration

import occtrl as oc
from occtrl.ik import RelativeFrameTask, RobotState


@pytest.mark.parametrize("name", ["talos", "g1"])
def test_jacobian_matches_finite_differences(name):
    robot = oc.robots.load(name)
    rng = np.random.default_rng(2)
    for mask in ("pose", "position"):
        q = random_configuration(robot, rng)
        task = RelativeFrameTask(robot, "left_hand", "right_hand", mask=mask)
        rel = robot.frame_placement(q, "right_hand").actInv(robot.frame_placement(q, "left_hand"))
        task.set_target(rel * pin.exp6(rng.uniform(-0.3, 0.3, 6)))
        J, Jfd = fd_jacobian(task, robot, q)
        np.testing.assert_allclose(J, Jfd, atol=1e-6)


def test_blind_to_moving_the_whole_robot():
    # moving the free-flyer moves both hands together: the relative pose does not change
    robot = oc.robots.load("talos")
    task = RelativeFrameTask(robot, "left_hand", "right_hand")
    st = RobotState(robot)
    st.update(robot.q0)
    task.prepare(st)
    J = task.compute_jacobian(st)
    np.testing.assert_allclose(J[:, :6], 0.0, atol=1e-12)
    np.testing.assert_allclose(task.compute_error(st), 0.0, atol=1e-12)
