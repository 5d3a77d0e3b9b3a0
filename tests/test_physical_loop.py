"""PhysicalLoop on MuJoCo Talos (reduced settings): the learned impedance drives the right
hand through the whole-body inverse dynamics. Checked: no fall, torques within the limits
exactly as commanded, soles pushing, the task holding the LQT's gains, the low-precision
direction yielding more than the high-precision one under the same push, snapshots that
continue the run exactly, the recorded arrays behind the metrics."""

from __future__ import annotations

import numpy as np
import pytest

import occtrl as oc
from occtrl.exceptions import InputError
from occtrl.ik import ComTask, FrameTask, PostureTask
from occtrl.inverse_dynamics import AccelerationTask, InverseDynamics, SoleContact
from occtrl.loops import JointFriction, LearnedImpedance, PhysicalLoop, TaskMap, TrajectoryPolicy, push_response, tracking_rms
from occtrl.sim import MujocoPlant, Push

PLANE = np.array([[0.0, 0.0], [-1.0, 0.0], [0.0, 1.0]])
DT, T, SCALE = 0.04, 40, 0.004  # LQT step (s), horizon, metres per controller unit


def reference(angle: float = 0.5) -> oc.Reference:
    """Two segments, 1.56 s in all; precisions 1 and 1/25 along axes turned by ``angle``
    (a direction 5x tighter in standard deviation), targets 12 and 20 units away."""
    mu, Q = np.zeros((T, 4)), np.zeros((T, 4, 4))
    R = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    mu[: T // 2, :2], mu[T // 2 :, :2] = [12.0, 4.0], [20.0, -6.0]
    Q[:, :2, :2] = R @ np.diag([1.0, 1 / 25]) @ R.T
    return oc.Reference(mu, Q, dt=DT)


def impedance(robot, angle: float = 0.5) -> LearnedImpedance:
    sol = oc.control.lqt(oc.control.Integrator(2, 2, DT), reference(angle), R=1e-4, x0=np.zeros(4))
    hand0 = robot.frame_placement(robot.q0, "right_hand").translation
    return LearnedImpedance(sol, TaskMap(hand0, PLANE, SCALE), normal_stiffness=100.0)


@pytest.fixture(scope="module")
def setup():
    plant = MujocoPlant("talos")
    robot = plant.robot
    imp = impedance(robot)
    soles = [SoleContact.from_sole(s, friction=0.5) for s in plant.plant_model.soles]
    hand = AccelerationTask(FrameTask(robot, "right_hand", mask="position"), stiffness=100.0)
    levels = [[AccelerationTask(ComTask(robot), stiffness=100.0), AccelerationTask(FrameTask(robot, "torso_2_link", mask="orientation"))],
              [hand], [AccelerationTask(PostureTask(robot, plant.q0), stiffness=30.0)]]  # fmt: skip
    loop = PhysicalLoop(plant, InverseDynamics(robot, soles, levels, joint_friction=False), [hand])
    plant.reset()
    nominal, snaps = loop.run(imp, 1.2, snapshot_at=[0.4])
    return plant, loop, imp, hand, nominal, snaps[0]


def test_unpushed_run_is_physical_and_tracks(setup):
    plant, loop, imp, hand, run, _ = setup
    tr = run.trajectory
    assert not run.fell and run.plant == "mujoco"
    effort = loop.wbc.effort_limit
    assert np.all(np.abs(tr.extra["tau_commanded"]) <= effort + 1e-12)
    np.testing.assert_array_equal(tr.tau, tr.extra["tau_commanded"])  # the plant applied what was asked: no clamping
    assert tr.contact_forces[:, :, 2].min() >= 0.0
    assert not run.relaxed.any()  # the hand's level always held
    assert set(run.status) == {"solved"}
    assert 1e3 * tracking_rms(run) < 5.0  # mm, friction compensated (MuJoCo simulates the URDF's 1 N·m per arm joint)
    # the hand task holds exactly the LQT's gains of the step in force at the end
    ref = imp(run.t[-1])
    np.testing.assert_array_equal(hand.stiffness, ref.stiffness[:, :])
    np.testing.assert_array_equal(hand.damping, ref.damping)


def test_metrics_arrays_are_the_recorded_trajectory(setup):
    """The run's hand positions are the forward kinematics of the recorded q, its reference
    the policy's at the recorded times (saved in the trajectory's extras)."""
    plant, loop, imp, hand, run, _ = setup
    tr = run.trajectory
    robot = plant.robot
    for k in (0, 333, len(tr.t) - 1):
        np.testing.assert_allclose(run.positions[k], robot.frame_placement(tr.q[k], "right_hand").translation, atol=1e-14)
        np.testing.assert_allclose(tr.extra["reference_position"][k], imp(tr.t[k]).at(tr.t[k])[0], atol=1e-14)
    e = np.linalg.norm([robot.frame_placement(q, "right_hand").translation for q in tr.q] - tr.extra["reference_position"], axis=1)
    assert tracking_rms(run) == pytest.approx(np.sqrt(np.mean(e**2)), rel=1e-12)


def test_snapshot_continues_the_run_exactly(setup):
    plant, loop, imp, hand, nominal, snap = setup
    again, _ = loop.run(imp, 0.3, start=snap)
    rows = np.searchsorted(nominal.t, again.t - 1e-9)
    np.testing.assert_allclose(again.t, nominal.t[rows])
    np.testing.assert_allclose(again.q, nominal.q[rows], atol=1e-9)


def test_low_precision_direction_yields_more(setup):
    """The same 1.5 N·s push on the hand along two orthogonal directions of the writing
    plane, under two references whose precise axes are swapped (so the arm's own inertia,
    different along the two, is the same in both): along each direction the hand deviates
    more when the direction is the low-precision one (minimal intervention)."""
    plant, loop, _, _, _, _ = setup
    step = int(0.4 // DT)
    peaks = {}
    for angle in (0.5, 0.5 + np.pi / 2):
        imp = impedance(plant.robot, angle)
        plant.reset()
        nominal, snaps = loop.run(imp, 0.9, snapshot_at=[0.4])
        low, high, prec = imp.precision_directions(step)
        assert prec[1] / prec[0] == pytest.approx(25.0)
        for name, d in (("low", low), ("high", high)):
            d = d * np.sign(d[np.argmax(np.abs(d))])
            run, _ = loop.run(imp, 0.5, pushes=[Push("right_hand", 1.5 * d, 0.05, snaps[0].t)], start=snaps[0])
            assert not run.fell and np.all(np.abs(run.trajectory.tau) <= loop.wbc.effort_limit + 1e-12)
            r = push_response(run, nominal, d, snaps[0].t)
            assert r.final < 0.9 * r.peak_norm  # on its way back (dry friction slows the compliant return)
            peaks[(round(float(d[2]), 6), name)] = r.peak
    # the same two world directions in both references
    dirs = sorted({k[0] for k in peaks})
    assert len(dirs) == 2, peaks
    for z in dirs:
        assert peaks[(z, "low")] > 1.3 * peaks[(z, "high")], peaks


def test_bad_input(setup):
    plant, loop, imp, hand, _, _ = setup
    with pytest.raises(InputError, match="not an AccelerationTask"):
        PhysicalLoop(plant, loop.wbc, [AccelerationTask(FrameTask(plant.robot, "left_hand", mask="position"))])
    with pytest.raises(InputError, match="already models the joint friction"):
        PhysicalLoop(plant, InverseDynamics(plant.robot, loop.wbc.contacts, loop.wbc.levels), [hand], friction=JointFriction(plant.robot))
    assert PhysicalLoop(plant, InverseDynamics(plant.robot, loop.wbc.contacts, loop.wbc.levels), [hand]).friction is None  # "auto"
    with pytest.raises(InputError, match="dimension"):
        loop.run(TrajectoryPolicy(np.zeros((1, 2)), 0.1), 0.01)
