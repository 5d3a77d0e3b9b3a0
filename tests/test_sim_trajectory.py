"""A run's trajectory: saved and read back as trajectory.npz, and replayed in the Meshcat
HTML page (keyframes at the recorded base placements)."""

from __future__ import annotations

import base64
import re

import numpy as np
import pinocchio as pin
import pytest

from occtrl.exceptions import DataFileError, InputError
from occtrl.sim import MujocoPlant, Push, StandingPD, Trajectory, run


@pytest.fixture(scope="module")
def pushed():
    plant = MujocoPlant("talos")
    tr = run(plant, StandingPD(plant.robot), 0.4, pushes=[Push("torso", [15.0, 0.0, 0.0], 0.05, 0.1)], record_every=2)
    return plant, tr


def test_record_layout(pushed):
    plant, tr = pushed
    T = 200
    assert tr.t.shape == (T,) and tr.dt == pytest.approx(2e-3)
    assert tr.q.shape == (T, 39) and tr.v.shape == (T, 38) and tr.tau.shape == (T, 32)
    assert tr.contact_forces.shape == (T, 2, 6) and tr.soles == ("left_foot", "right_foot")
    np.testing.assert_allclose(np.diff(tr.t), 2e-3)
    assert not tr.fell and tr.fall_reason == "" and tr.realtime_factor > 0
    assert tr.v[60:, 0].max() > 0.05  # the push moved the base forward


def test_save_load_round_trip(pushed, tmp_path):
    _, tr = pushed
    path = tr.save(tmp_path / "trajectory.npz")
    back = Trajectory.load(path)
    for k in ("t", "q", "v", "tau", "contact_forces"):
        np.testing.assert_array_equal(getattr(back, k), getattr(tr, k))
    assert (back.soles, back.dt, back.robot, back.fall_reason) == (tr.soles, tr.dt, tr.robot, tr.fall_reason)
    assert np.isnan(back.fall_time) and back.realtime_factor == tr.realtime_factor
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(DataFileError, match="bad.npz"):
        Trajectory.load(tmp_path / "bad.npz")


def test_frames_for_the_viewer(pushed):
    _, tr = pushed
    qs, dt = tr.frames(fps=25.0)
    assert dt == pytest.approx(0.04) and len(qs) == 10
    np.testing.assert_array_equal(qs[1], tr.q[20])
    with pytest.raises(InputError):
        tr.frames(fps=0.0)


def test_replay_in_meshcat_html(pushed, tmp_path):
    umsgpack = pytest.importorskip("umsgpack")
    from occtrl.viz import MeshcatViewer, external_urls

    plant, tr = pushed
    qs, dt = tr.frames(fps=25.0)
    with MeshcatViewer(plant.robot) as viewer:
        path = viewer.save_html(tmp_path / "replay.html", qs, dt=dt)
    html = path.read_text(encoding="utf-8")
    assert external_urls(html) == []
    cmds = [umsgpack.unpackb(base64.b64decode(b)) for b in re.findall(r'occtrl_b64\("([A-Za-z0-9+/=]+)"\)', html)]
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    robot = plant.robot
    vm = robot.visual_model
    i = next(i for i, g in enumerate(vm.geometryObjects) if g.parentJoint == 1)  # a mesh on the base
    keys = {t["name"]: t["keys"] for t in clips[f"/meshcat/talos/visuals/{vm.geometryObjects[i].name}"]["tracks"]}[".position"]
    assert len(keys) == len(qs)
    vd = vm.createData()
    for k in (0, len(qs) - 1):
        pin.forwardKinematics(robot.model, robot.data, qs[k])
        pin.updateGeometryPlacements(robot.model, robot.data, vm, vd)
        np.testing.assert_allclose(keys[k]["value"], vd.oMg[i].translation, atol=1e-6)
    assert keys[-1]["value"][0] > keys[0]["value"][0] + 0.01  # pushed forward
