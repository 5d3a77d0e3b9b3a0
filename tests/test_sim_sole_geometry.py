"""Sole rectangles from MuJoCo's meshes against the same footprint from Pinocchio's own
collision geometry (coal's loader, another reader of the same files)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import occtrl as oc
from occtrl.sim import build_plant_model
from occtrl.sim.sole_geometry import FOOTPRINT_BAND


@pytest.mark.parametrize("name", ["talos"])  # STL: MuJoCo and coal decode the files independently
def test_footprint_matches_pinocchio_collision_meshes(name):
    robot = oc.robots.load(name)
    pm = build_plant_model(robot)
    cm = robot.collision_model
    gd = pin.GeometryData(cm)
    pin.updateGeometryPlacements(robot.model, robot.data, cm, gd, pm.q0)
    for sole in pm.soles:
        T = robot.frame_placement(pm.q0, sole.frame)
        joint = robot.model.frames[robot.frame_id(sole.frame)].parentJoint
        pts = []
        for i, obj in enumerate(cm.geometryObjects):
            if obj.parentJoint == joint and hasattr(obj.geometry, "vertices"):
                v = np.asarray(obj.geometry.vertices())
                pts.append(v @ gd.oMg[i].rotation.T + gd.oMg[i].translation)
        local = (np.vstack(pts) - T.translation) @ T.rotation
        low = local[local[:, 2] <= local[:, 2].min() + FOOTPRINT_BAND]
        np.testing.assert_allclose(sole.center[2], local[:, 2].min(), atol=1e-6)
        np.testing.assert_allclose(sole.center[:2], 0.5 * (low[:, :2].min(0) + low[:, :2].max(0)), atol=1e-6)
        np.testing.assert_allclose(sole.half_size, 0.5 * (low[:, :2].max(0) - low[:, :2].min(0)), atol=1e-6)


def test_corners_counter_clockwise():
    pm = build_plant_model(oc.robots.load("talos"))
    c = pm.soles[0].corners()
    area = 0.5 * sum(c[i, 0] * c[(i + 1) % 4, 1] - c[(i + 1) % 4, 0] * c[i, 1] for i in range(4))
    assert area == pytest.approx(4 * np.prod(pm.soles[0].half_size))
