"""The in-process scene keeps what meshcat's server keeps: the same page, no server."""

from __future__ import annotations

import base64
import re

import numpy as np
import pytest

import occtrl as oc
from occtrl.exceptions import OcctrlError
from occtrl.viz import MeshcatViewer

umsgpack = pytest.importorskip("umsgpack")


UUID = re.compile(r"^[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}$")


def decoded(html: str) -> list:
    """The page's commands, with meshcat's random object ids blanked."""

    def strip(x):
        if isinstance(x, str) and UUID.match(x):
            return "<uuid>"
        if isinstance(x, dict):
            return {k: strip(v) for k, v in x.items()}
        if isinstance(x, list):
            return [strip(v) for v in x]
        if isinstance(x, umsgpack.Ext):
            return (x.type, x.data)
        return x

    blobs = re.findall(r'occtrl_b64\("([A-Za-z0-9+/=]+)"\)', html)
    return [strip(umsgpack.unpackb(base64.b64decode(b))) for b in blobs]


def scene(viewer: MeshcatViewer, robot, tmp_path, name: str) -> str:
    viewer.draw_target("goal", [0.3, 0.0, 1.0])
    viewer.draw_path("line", [[0.3, -0.5, 0.8], [0.4, -0.4, 1.0]])
    viewer.draw_frame("gone", np.eye(4))
    viewer.delete("gone")  # a deleted subtree is not in the page
    qs = np.tile(robot.q0, (4, 1))
    qs[:, 9] += np.linspace(0.0, 0.5, 4)
    return viewer.save_html(tmp_path / name, qs, dt=0.1, com=True).read_text()


def test_page_equals_the_servers_page(tmp_path):
    robot = oc.robots.load("simple_humanoid")
    with MeshcatViewer(robot, server=False) as offline:
        assert offline.server is None
        with pytest.raises(OcctrlError, match="no server"):
            _ = offline.url
        a = decoded(scene(offline, robot, tmp_path, "a.html"))
    with MeshcatViewer(robot) as live:
        b = decoded(scene(live, robot, tmp_path, "b.html"))
    assert len(a) == len(b) > 40 and a == b
    paths = [c.get("path") for c in a]
    assert "/meshcat/markers/frames/gone" not in paths and "/meshcat/markers/targets/goal/sphere" in paths
