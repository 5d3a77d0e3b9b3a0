"""FrameTask (6-D pose and masked variants): Jacobians against finite differences, targets."""

import numpy as np
import pinocchio as pin
import pytest
from ik_support import fd_jacobian, random_configuration

import occtrl as oc
from occtrl.exceptions import InputError, UnknownNameError
from occtrl.ik import FrameOrientationTask, FramePositionTask, FrameTask, RobotState


@pytest.fixture(scope="module", params=["talos", "g1"])
def robot(request):
    return oc.robots.load(request.param)


@pytest.mark.parametrize("mask", ["pose", "position", "orientation", (1, 0, 1, 0, 1, 0)])
@pytest.mark.parametrize("frame", ["right_hand", "left_foot"])
def test_jacobian_matches_finite_differences(robot, mask, frame):
    rng = np.random.default_rng(0)
    for _ in range(2):
        q = random_configuration(robot, rng)
        task = FrameTask(robot, frame, mask=mask)
        M = robot.frame_placement(q, frame)
        # a target 0.2 m / 0.5 rad away: non-zero errors, far from the log3 cut at pi
        task.set_target(M * pin.exp6(np.r_[rng.uniform(-0.2, 0.2, 3), rng.uniform(-0.5, 0.5, 3)]))
        J, Jfd = fd_jacobian(task, robot, q)
        assert J.shape == (task.dim, robot.nv)
        np.testing.assert_allclose(J, Jfd, atol=1e-6)


def test_position_and_orientation_variants(robot):
    rng = np.random.default_rng(1)
    q = random_configuration(robot, rng)
    M = robot.frame_placement(q, "right_hand")
    pos = FramePositionTask(robot, "right_hand", target=M.translation + 0.1)
    rot = FrameOrientationTask(robot, "right_hand", target=M.rotation @ pin.exp3(np.array([0.3, 0.0, 0.0])))
    for t in (pos, rot):
        J, Jfd = fd_jacobian(t, robot, q)
        np.testing.assert_allclose(J, Jfd, atol=1e-6)
    st = RobotState(robot)
    st.update(q)
    np.testing.assert_allclose(pos.compute_error(st), -0.1 * np.ones(3), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(rot.compute_error(st)), 0.3, atol=1e-12)


def test_holds_pose_of_first_step_without_target(robot):
    task = FrameTask(robot, "left_foot")
    st = RobotState(robot)
    st.update(robot.q0)
    task.prepare(st)
    np.testing.assert_allclose(task.compute_error(st), 0.0, atol=1e-12)
    np.testing.assert_allclose(task.target.translation, robot.frame_placement(robot.q0, "left_foot").translation)


def test_position_target_keeps_orientation_target(robot):
    task = FrameTask(robot, "right_hand")
    st = RobotState(robot)
    st.update(robot.q0)
    task.prepare(st)
    R = task.R_target.copy()
    p = np.array([0.3, -0.2, 1.0])
    task.set_target(p)
    np.testing.assert_array_equal(task.p_target, p)
    np.testing.assert_array_equal(task.R_target, R)
    p[0] = 99.0  # the task copied the caller's array
    assert task.p_target[0] == 0.3


def test_bad_input(robot):
    with pytest.raises(UnknownNameError, match="right_hand"):
        FrameTask(robot, "right_hnd")
    task = FrameTask(robot, "right_hand", mask="position")
    with pytest.raises(InputError, match="non-finite"):
        task.set_target(np.array([0.1, np.nan, 0.2]))
    with pytest.raises(InputError):
        task.set_target(np.zeros(5))
    with pytest.raises(InputError):
        FrameTask(robot, "right_hand", mask="elbow")
    with pytest.raises(InputError, match="rotation"):
        task.set_target(2 * np.eye(3))
