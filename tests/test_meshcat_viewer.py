"""Meshcat viewer: self-contained animated HTML (meshes inline, T keyframes that match
Pinocchio's placements), server life cycle, and a headless-Chromium screenshot."""

from __future__ import annotations

import base64
import contextlib
import os
import re
import signal
import subprocess
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import occtrl as oc
from occtrl.exceptions import InputError, OcctrlError
from occtrl.viz import MeshcatViewer, external_urls

umsgpack = pytest.importorskip("umsgpack")  # meshcat's own dependency

T_FRAMES = 6
DT = 0.1
CHROMIUM = Path("/usr/bin/chromium")


def commands(html: str) -> list[dict]:
    """Decode the drawing commands meshcat inlines as base64 msgpack data URLs."""
    blobs = re.findall(r'occtrl_b64\("([A-Za-z0-9+/=]+)"\)', html)
    assert "fetch(" not in html.split("MeshCat.Viewer(", 1)[1]  # decoded in order, no loads
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def arm_motion(robot: oc.robots.Robot, joint: str, amplitude: float) -> np.ndarray:
    qs = np.tile(robot.q0, (T_FRAMES, 1))
    idx = robot.model.idx_qs[robot.model.getJointId(joint)]
    qs[:, idx] += np.linspace(0.0, amplitude, T_FRAMES)
    return qs


@pytest.fixture(scope="module")
def talos(tmp_path_factory):
    robot = oc.robots.load("talos")
    qs = arm_motion(robot, "arm_right_4_joint", -1.2)
    path = tmp_path_factory.mktemp("viewer") / "talos.html"
    with MeshcatViewer(robot) as viewer:
        viewer.draw_frame("left_foot", robot.frame_placement(robot.q0, "left_foot"))
        viewer.draw_path("line", [[0.3, -0.5, 0.8], [0.4, -0.4, 1.0], [0.5, -0.3, 0.9]])
        hand = np.stack([robot.frame_placement(q, "right_hand").translation for q in qs])
        viewer.save_html(path, qs, dt=DT, loop=False, com=True, targets={"hand": hand})
        proc = viewer.server.proc
    return robot, qs, path, path.read_text(encoding="utf-8"), proc


def test_html_is_self_contained_with_meshes_inline(talos) -> None:
    robot, _, _, html, _ = talos
    assert external_urls(html) == []
    assert not re.search(r"(src|href)\s*=\s*[\"']?(https?:)?//", html)
    objects = {c["path"]: c["object"] for c in commands(html) if c["type"] == "set_object"}
    meshes = 0
    for geom in robot.visual_model.geometryObjects:
        node = f"/meshcat/talos/visuals/{geom.name}"
        assert node in objects, f"{geom.name} missing from the page"
        if geom.meshPath.lower().endswith(".stl"):
            data = objects[node]["geometries"][0]["data"]  # a msgpack Ext holding the file's bytes
            assert data.data == Path(geom.meshPath).read_bytes(), f"{geom.name}: mesh bytes differ"
            meshes += 1
    assert meshes >= 30  # Talos's STL meshes are all inline, byte for byte
    assert "/meshcat/markers/frames/left_foot" in objects and "/meshcat/markers/paths/line" in objects


def _decomposed_scale(M: np.ndarray) -> np.ndarray:
    """three.js ``Matrix4.decompose``: column norms, the first negated if det < 0."""
    s = np.linalg.norm(M[:3, :3], axis=0)
    if np.linalg.det(M[:3, :3]) < 0:
        s[0] = -s[0]
    return s


def test_animation_holds_T_frames_matching_pinocchio(talos) -> None:
    robot, qs, _, html, _ = talos
    cmds = commands(html)
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    assert anim["options"]["repetitions"] == 1
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    statics = {c["path"]: np.array(c["matrix"]).reshape(4, 4).T for c in cmds if c["type"] == "set_transform"}
    model, data = robot.model, robot.model.createData()
    vm = robot.visual_model
    vd = vm.createData()
    for geom in vm.geometryObjects:
        clip = clips[f"/meshcat/talos/visuals/{geom.name}"]
        assert clip["fps"] == pytest.approx(1.0 / DT)
        tracks = {t["name"]: t["keys"] for t in clip["tracks"]}
        assert [k["time"] for k in tracks[".position"]] == list(range(T_FRAMES))
        assert len(tracks[".quaternion"]) == T_FRAMES
    # every keyframe, composed with the scale three.js takes from the static transform,
    # reproduces Pinocchio's (scaled, possibly mirrored) placement of the body
    for t in (0, T_FRAMES - 1):
        pin.forwardKinematics(model, data, qs[t])
        pin.updateGeometryPlacements(model, data, vm, vd)
        for i, geom in enumerate(vm.geometryObjects):
            node = f"/meshcat/talos/visuals/{geom.name}"
            tracks = {tr["name"]: tr["keys"] for tr in clips[node]["tracks"]}
            x, y, z, w = tracks[".quaternion"][t]["value"]
            R = pin.Quaternion(w, x, y, z).toRotationMatrix()
            scale = _decomposed_scale(statics[node])
            expected = vd.oMg[i].homogeneous.copy()
            expected[:3, :3] = expected[:3, :3] * np.asarray(geom.meshScale)
            np.testing.assert_allclose(R * scale, expected[:3, :3], atol=1e-6, err_msg=f"{geom.name} t={t}")
            np.testing.assert_allclose(tracks[".position"][t]["value"], expected[:3, 3], atol=1e-6)
    # the moving markers follow their tracks
    hand = clips["/meshcat/markers/targets/hand"]["tracks"][0]["keys"]
    np.testing.assert_allclose(hand[-1]["value"], robot.frame_placement(qs[-1], "right_hand").translation, atol=1e-9)
    com = clips["/meshcat/markers/com"]["tracks"][0]["keys"]
    np.testing.assert_allclose(com[-1]["value"], robot.com(qs[-1]), atol=1e-9)


def test_server_is_ended_on_close(talos) -> None:
    *_, proc = talos
    assert proc.poll() is not None


def test_robot_without_meshes_is_drawn_as_a_skeleton(tmp_path) -> None:
    robot = oc.robots.load("simple_humanoid")
    assert robot.visual_model.ngeoms == 0
    qs = arm_motion(robot, robot.model.names[2], 0.8)
    qs0 = qs.copy()
    viewer = MeshcatViewer(robot)
    try:
        path = viewer.save_html(tmp_path / "sh.html", qs, dt=DT)
        with pytest.raises(InputError, match="shape"):
            viewer.display(np.zeros(3))
        bad = qs[0].copy()
        bad[4] = np.nan
        with pytest.raises(InputError, match="non-finite"):
            viewer.display(bad)
        with pytest.raises(InputError, match="T, "):
            viewer.save_html(tmp_path / "x.html", qs[:, :5])
        with pytest.raises(InputError, match="marker name"):
            viewer.draw_target("a/b", [0, 0, 1])
        proc = viewer.server.proc
    finally:
        viewer.close()
    assert proc.poll() is not None
    with pytest.raises(OcctrlError, match="closed"):
        viewer.display(robot.q0)
    np.testing.assert_array_equal(qs, qs0)
    clips = {a["path"]: a["clip"] for c in commands(path.read_text()) if c["type"] == "set_animation" for a in c["animations"]}
    bones = [p for p in clips if "/skeleton/bone_" in p]
    assert len(bones) >= 10
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, qs[-1])
    for node in bones:
        j = int(node.rsplit("_", 1)[1])
        mid = 0.5 * (data.oMi[j].translation + data.oMi[robot.model.parents[j]].translation)
        keys = {t["name"]: t["keys"] for t in clips[node]["tracks"]}[".position"]
        assert len(keys) == T_FRAMES
        np.testing.assert_allclose(keys[-1]["value"], mid, atol=1e-9)


@pytest.mark.skipif(not CHROMIUM.exists(), reason="/usr/bin/chromium not installed (apt-get install chromium)")
def test_screenshot_in_headless_chromium_shows_the_robot(talos, tmp_path) -> None:
    *_, page, _, _ = talos
    png = tmp_path / "out.png"
    cmd = [
        str(CHROMIUM), "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run", "--use-gl=swiftshader",
        "--enable-unsafe-swiftshader", "--virtual-time-budget=3000", "--window-size=400,300",
        f"--user-data-dir={tmp_path / 'profile'}", f"--screenshot={png}", page.as_uri(),
    ]
    # output to a file, not a pipe: chromium's helper processes may keep a pipe open after
    # the browser exits; its own session lets us end exactly the processes it started
    with open(tmp_path / "chromium.log", "wb") as log:
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        try:
            proc.wait(timeout=120)
        finally:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert png.exists(), (tmp_path / "chromium.log").read_text(errors="replace")[-2000:]
    from PIL import Image

    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    w = img.shape[1]
    # meshcat's background (sky gradient, horizon, grid lines seen edge-on) is constant
    # along each image row: robot pixels are those far from their row's median colour.
    # Measured at 400x300: Talos 11% of the central third, an empty scene 0.4%.
    robot_px = np.abs(img - np.median(img, axis=1, keepdims=True)).sum(axis=-1) > 60
    robot_px[:25] = False  # the "Open Controls" bar
    centre, sides = robot_px[:, w // 3 : 2 * w // 3], np.hstack([robot_px[:, : w // 4], robot_px[:, -w // 4 :]])
    assert centre.mean() > 0.03, f"only {centre.mean():.2%} robot pixels in the centre: blank render?"
    assert sides.mean() < 0.02, f"{sides.mean():.2%} non-background pixels at the sides"


def test_cli_view_parser_knows_the_viewer() -> None:
    from occtrl.cli import build_parser

    args = build_parser().parse_args(["view", "simple_humanoid"])
    assert args.robot == "simple_humanoid" and args.func.__name__ == "_cmd_view"


def test_external_url_check_tells_resources_from_namespaces() -> None:
    page = '<script>document.createElementNS("http://www.w3.org/1999/xhtml","canvas")</script>'
    assert external_urls(page) == []
    assert external_urls(page + '<img src="https://example.org/a.png">') == ["https://example.org/a.png"]
    assert external_urls("fetch('http://127.0.0.1:7000/x')") == ["http://127.0.0.1:7000/x"]
