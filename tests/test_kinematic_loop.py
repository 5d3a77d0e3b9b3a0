"""KinematicLoop: targets reached by the strict IK, the MPC policy equal to the loop written
out by hand (as the bimanual problem had it), kinematic pushes."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import occtrl as oc
from occtrl.exceptions import InputError
from occtrl.ik import IK, FrameTask, PostureTask, SupportPolygonTask
from occtrl.loops import KinematicLoop, MPCPolicy, TrajectoryPolicy

DT = 0.02


@pytest.fixture(scope="module")
def robot():
    return oc.robots.load("talos")


def make_ik(robot):
    hand = FrameTask(robot, "right_hand", mask="position")
    feet = [FrameTask(robot, "left_foot"), FrameTask(robot, "right_foot")]
    return IK(robot, levels=[feet + [SupportPolygonTask(robot)], [hand], [PostureTask(robot)]], mode="strict"), hand


def test_targets_are_reached_and_feet_held(robot):
    ik, hand = make_ik(robot)
    q0 = np.array(robot.q0)
    start = robot.frame_placement(q0, "right_hand").translation
    path = start + np.linspace(0, 1, 30)[:, None] * np.array([0.15, -0.05, 0.2])
    run = KinematicLoop(ik, [hand], DT).run(q0, TrajectoryPolicy(path, DT), 29)
    np.testing.assert_allclose(run.positions, path, atol=2e-4)  # one linearized IK step per target: 5 mm steps, O(step²) left
    np.testing.assert_allclose(run.reference, path, atol=1e-12)
    assert oc.loops.frame_drift(robot, q0, run.q[-1], ["left_foot", "right_foot"]) < 1e-6
    assert run.plant == "kinematic" and not run.fell and not run.relaxed.any()
    np.testing.assert_array_equal(q0, robot.q0)  # the caller's q0 untouched


def test_mpc_policy_is_the_loop_written_out(robot):
    """MPCPolicy in the kinematic loop, against the loop written by hand: measured hand,
    velocity from the last plan, the plan's next state as the IK target."""
    q0 = np.array(robot.q0)
    start = robot.frame_placement(q0, "right_hand").translation
    goal = start + np.array([0.2, -0.05, 0.25])
    system = oc.control.Integrator(dim=3, order=2, dt=DT)
    ref = oc.Reference.via_points(30, {-1: (np.r_[goal, np.zeros(3)], np.diag([1.0] * 3 + [0.1] * 3))})
    bounds = dict(u_min=-2.0, u_max=2.0, x_min=np.r_[np.full(3, -np.inf), np.full(3, -0.6)], x_max=np.r_[np.full(3, np.inf), np.full(3, 0.6)])
    steps, push_at = 60, 25

    def push(q):
        dv = np.zeros(robot.nv)
        dv[robot.model.joints[robot.model.getJointId("torso_1_joint")].idx_v] = 0.1
        return pin.integrate(robot.model, q, dv)

    ik, hand = make_ik(robot)
    mpc = oc.control.MPC(system, horizon=15, R=1e-4, solver="daqp", **bounds)
    q, x, qs, us = q0.copy(), np.r_[start, np.zeros(3)], [q0.copy()], []
    for k in range(steps):
        if k == push_at:
            q = push(q)
        x = np.r_[robot.frame_placement(q, "right_hand").translation, x[3:]]
        res = mpc.solve(k, x, ref)
        x = res.plan_x[1].copy()
        hand.set_target(x[:3])
        q, _ = ik.step(q, DT)
        qs.append(q)
        us.append(res.u)

    ik, hand = make_ik(robot)
    policy = MPCPolicy(oc.control.MPC(system, horizon=15, R=1e-4, solver="daqp", **bounds), ref)
    run = KinematicLoop(ik, [hand], DT).run(q0, policy, steps, disturbances={push_at: push})
    np.testing.assert_allclose(run.q[-1], qs[-1], atol=1e-10)
    # the policy's targets come from the reference's exact ZOH reconstruction, the hand loop's
    # from the plan: equal to round-off; the MPC's piecewise-linear (active-set) map after the
    # push amplifies that round-off to ~1e-8 in the commands (m/s^2)
    np.testing.assert_allclose(np.array([r.u for r in policy.results]), np.array(us), atol=1e-7)


def test_mpc_schedule_switches(robot):
    system = oc.control.Integrator(dim=3, order=2, dt=DT)
    a = oc.Reference.via_points(10, {-1: (np.zeros(6), np.eye(6))})
    b = oc.Reference.via_points(10, {-1: (np.ones(6), np.eye(6))})
    policy = MPCPolicy(oc.control.MPC(system, horizon=5, R=1e-3), [(0.0, a), (0.1, b)])
    assert policy.reference_at(0.05) is a and policy.reference_at(0.1) is b
    r = policy(0.1, np.zeros(6))
    assert r.t1 == pytest.approx(0.12) and (r.acceleration > 0).all()  # heading for b's targets
    with pytest.raises(InputError, match="measured task state"):
        policy(0.0, None)


def test_bad_input(robot):
    ik, hand = make_ik(robot)
    with pytest.raises(InputError, match="mask='position'"):
        KinematicLoop(ik, [FrameTask(robot, "left_foot")], DT)
    with pytest.raises(InputError, match="not in the IK"):
        KinematicLoop(ik, [FrameTask(robot, "left_hand", mask="position")], DT)
    with pytest.raises(InputError, match="steps"):
        KinematicLoop(ik, [hand], DT).run(robot.q0, TrajectoryPolicy(np.zeros((1, 3)), DT), 0)
