"""The inverse dynamics on the physical plant (Talos in MuJoCo, occtrl.sim): standing still,
a hand tracking a moving target with the feet flat, the torques applied as asked."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from test_inverse_dynamics import equations_of_motion

from occtrl.ik import ComTask, FrameTask, PostureTask
from occtrl.inverse_dynamics import AccelerationTask, InverseDynamics, SoleContact
from occtrl.sim import MujocoPlant, Push, run


@pytest.fixture(scope="module")
def plant():
    return MujocoPlant("talos")


def standing_wbc(plant, hand_stiffness=100.0):
    robot = plant.robot
    soles = [SoleContact.from_sole(s, friction=0.5) for s in plant.plant_model.soles]
    com = AccelerationTask(ComTask(robot), stiffness=100.0)
    torso = AccelerationTask(FrameTask(robot, "torso_2_link", mask="orientation"), stiffness=100.0)
    hand = AccelerationTask(FrameTask(robot, "right_hand", mask="position"), stiffness=hand_stiffness)
    posture = AccelerationTask(PostureTask(robot, plant.q0), stiffness=100.0)
    return InverseDynamics(robot, soles, [[com, torso], [hand], [posture]]), hand


class Recorder:
    """The controller, recording each step's report."""

    def __init__(self, wbc, before=None):
        self.wbc, self.before, self.infos = wbc, before, []

    def __call__(self, t, x):
        if self.before is not None:
            self.before(t)
        tau = self.wbc(t, x)
        self.infos.append(self.wbc.info)
        return tau


def feet(plant, q):
    return [plant.robot.frame_placement(q, s.frame) for s in plant.plant_model.soles]


def test_stands_still_two_seconds(plant):
    """[CoM, torso] > [hand] > [posture] holds Talos still: after the soles settle into
    MuJoCo's soft contact (the first 0.2 s: ~1 mm), the CoM drifts less than 0.1 mm and the
    feet less than 10 um over the next 1.8 s; every step's answer satisfies the dynamics,
    the torques are within the limits and are what the plant applied (no clamping), the
    contact forces push, and the wrenches the WBC planned are the ones MuJoCo produced."""
    plant.reset()
    wbc, _ = standing_wbc(plant)
    ctrl = Recorder(wbc)
    tr = run(plant, ctrl, 2.0)
    assert not tr.fell
    settled = 200
    com = [plant.robot.com(q) for q in (tr.q[settled], tr.q[-1])]
    assert np.linalg.norm(com[1] - com[0]) < 1e-4
    for M0, M1 in zip(feet(plant, tr.q[settled]), feet(plant, tr.q[-1])):
        assert np.linalg.norm(M1.translation - M0.translation) < 1e-5
        assert np.abs(M0.rotation.T @ M1.rotation - np.eye(3)).max() < 1e-4
    infos = ctrl.infos
    assert all(i.status == "solved" for i in infos)
    assert max(i.dynamics_residual for i in infos) < 1e-8
    for k in range(0, len(infos), 50):  # the equations of motion recomputed by crba / rnea (with the URDF's friction)
        dyn, contact = equations_of_motion(plant.robot, tr.q[k], tr.v[k], infos[k])
        assert np.abs(dyn).max() < 1e-8 and np.abs(contact).max() < 1e-8
    tau = np.array([i.tau for i in infos])
    assert np.all(np.abs(tau) <= wbc.effort_limit + 1e-12)
    np.testing.assert_array_equal(tr.tau, tau)  # the plant applied exactly what was asked
    local = np.array([i.local_wrenches for i in infos])
    assert local[:, :, 2].min() > 0
    cones = np.array([c.cone for c in wbc.contacts])
    assert np.einsum("kij,tkj->tki", cones, local).max() < 1e-9
    planned = np.array([i.wrenches for i in infos])[settled:]
    measured = tr.contact_forces[settled:]
    assert np.abs(planned[:, :, :3] - measured[:, :, :3]).max() < 1.0  # N, of ~440 N per foot
    assert np.abs(planned[:, :, 2].sum(1) - plant.mass * 9.81).max() < 1.0


def test_hand_tracks_a_moving_target_with_the_feet_flat(plant):
    """The right hand follows a 5 cm circle at 0.5 Hz (position, velocity and acceleration
    references) within 2 mm RMS while the CoM and torso hold; the soles stay flat on the
    ground after settling: all four corners of each sole box touch the ground at every step,
    the soles sink and tilt only as MuJoCo's soft contact does under the moving load (height
    within 0.2 mm, roll and pitch within 2 mrad) and its soft friction lets them slide 0.8 mm
    (measured; within 2 mm); the torques stay within the limits."""
    plant.reset()
    wbc, hand = standing_wbc(plant, hand_stiffness=400.0)
    p0 = plant.robot.frame_placement(plant.q0, "right_hand").translation.copy()
    w, r = 2 * np.pi * 0.5, 0.05

    def reference(t):
        c, s = np.cos(w * t), np.sin(w * t)
        return p0 + r * np.array([0.0, c - 1.0, s]), r * w * np.array([0.0, -s, c]), -r * w * w * np.array([0.0, c, s])

    geoms = [s.geoms[0] for s in plant.plant_model.soles]
    corners = []

    def before(t):
        hand.set_reference(*reference(t))
        g = plant.data.contact.geom[: plant.data.ncon]
        corners.append([int(np.sum((g == k).any(axis=1))) for k in geoms])  # contacts of each sole box

    ctrl = Recorder(wbc, before=before)
    tr = run(plant, ctrl, 2.0)
    assert not tr.fell
    settled = 200
    err = [np.linalg.norm(plant.robot.frame_placement(q, "right_hand").translation - reference(t)[0]) for t, q in zip(tr.t[settled:], tr.q[settled:])]
    rms = float(np.sqrt(np.mean(np.square(err))))
    assert rms < 2e-3, rms
    for k in range(settled, len(tr.t), 100):
        for M0, M1 in zip(feet(plant, tr.q[settled]), feet(plant, tr.q[k])):
            d = M1.translation - M0.translation
            assert abs(d[2]) < 2e-4 and np.linalg.norm(d[:2]) < 2e-3
            assert np.abs(pin.log3(M0.rotation.T @ M1.rotation)[:2]).max() < 2e-3
    assert np.all(np.array(corners[settled:]) == 4)
    tau = np.array([i.tau for i in ctrl.infos])
    assert np.all(np.abs(tau) <= wbc.effort_limit)
    np.testing.assert_array_equal(tr.tau, tau)
    assert all(i.ok for i in ctrl.infos) and max(i.dynamics_residual for i in ctrl.infos) < 1e-8


def sole_cop(plant, q, wrenches):
    """Each loaded sole's centre of pressure (n_soles, 2) in its foot frame (NaN below 20 N):
    the point of the sole's plane about which the measured ground wrench has no tangential
    moment, the quantity the WBC's cone rows hold in the rectangle."""
    out = np.full((len(plant.plant_model.soles), 2), np.nan)
    for i, s in enumerate(plant.plant_model.soles):
        R = plant.robot.frame_placement(q, s.frame).rotation
        f, t = R.T @ wrenches[i, :3], R.T @ wrenches[i, 3:]  # about the foot frame's origin
        if f[2] > 20.0:
            z = s.center[2]
            out[i] = [(z * f[0] - t[1]) / f[2], (t[0] + z * f[1]) / f[2]]
    return out


def test_sole_boxes_are_the_wbc_rectangles(plant):
    """The plant's contact boxes have their bottom faces exactly on the rectangles the WBC's
    SoleContact holds the centre of pressure in (box vertices from MuJoCo, foot frame)."""
    import mujoco

    m, d = plant.model, plant.data
    plant.reset()
    mujoco.mj_kinematics(m, d)
    for s in plant.plant_model.soles:
        c = SoleContact.from_sole(s)
        g = s.geoms[0]
        R, p, half = d.geom_xmat[g].reshape(3, 3), d.geom_xpos[g], m.geom_size[g]
        bottom = np.array([[sx * half[0], sy * half[1], -half[2]] for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))])
        X = plant.robot.frame_placement(plant.q, s.frame)
        local = (p + bottom @ R.T - X.translation) @ X.rotation
        corners = c.center + np.array([[1, 1, 0], [-1, 1, 0], [-1, -1, 0], [1, -1, 0]]) * np.r_[c.half_size, 0.0]
        np.testing.assert_allclose(local, corners, atol=1e-9)


@pytest.mark.parametrize("impulse", [0.0, 20.0])
def test_measured_cop_stays_in_the_sole(plant, impulse):
    """Standing, and after a 20 N s torso push, the centre of pressure of MuJoCo's ground
    wrench on each sole stays within its rectangle: to 0.1 mm standing (measured 0.06 mm, the
    first steps), to 4 mm pushed (measured 3.6 mm with this stack, 0.7 mm with the hand at
    K = 400). Not a geometry mismatch (the boxes are the rectangles, test above): the WBC
    holds its planned wrench's CoP in the rectangle, at its edge when pushed, and the
    plant's soft contact lets that sole roll on the edge and sink (its contact points then
    lie up to 8 mm above the sole plane, and the tangential force times that height moves
    the CoP out)."""
    plant.reset()
    wbc, _ = standing_wbc(plant)
    soles = plant.plant_model.soles
    worst = 0.0

    def ctrl(t, x):
        nonlocal worst
        tau = wbc(t, x)
        cop = sole_cop(plant, plant.q, plant.sole_wrenches())
        for i, s in enumerate(soles):
            if np.isfinite(cop[i]).all():
                worst = max(worst, float((np.abs(cop[i] - s.center[:2]) - s.half_size).max()))
        return tau

    pushes = [Push("torso", [impulse, 0.0, 0.0], 0.1, 0.5)] if impulse else []
    tr = run(plant, ctrl, 1.5, pushes)
    assert not tr.fell
    assert worst < (1e-4 if not impulse else 4e-3), worst
