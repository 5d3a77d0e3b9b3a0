"""The viewer's visual model (mesh paths, meshes not loaded) equals Pinocchio's."""

import numpy as np
import pytest

import occtrl as oc
from occtrl.exceptions import DataFileError
from occtrl.viz.visual_geometry import resolve_uri, visual_model


@pytest.mark.parametrize("name", ["talos", "icub"])
def test_equals_pinocchios_visual_model(name):
    robot = oc.robots.load(name)
    light, full = visual_model(robot), robot.visual_model
    assert light.ngeoms == full.ngeoms > 20
    for a, b in zip(light.geometryObjects, full.geometryObjects):
        assert (a.name, a.meshPath, a.parentJoint, a.parentFrame, a.overrideMaterial) == (b.name, b.meshPath, b.parentJoint, b.parentFrame, b.overrideMaterial)
        assert type(a.geometry) is type(b.geometry)
        np.testing.assert_allclose(a.placement.homogeneous, b.placement.homogeneous, atol=1e-15)
        np.testing.assert_array_equal(a.meshScale, b.meshScale)
        np.testing.assert_array_equal(a.meshColor, b.meshColor)


def test_resolve_uri(tmp_path):
    (tmp_path / "pkg" / "m").mkdir(parents=True)
    (tmp_path / "pkg" / "m" / "a.stl").write_text("")
    urdf = tmp_path / "robots" / "r.urdf"
    assert resolve_uri("package://pkg/m/a.stl", urdf, [str(tmp_path)]) == str(tmp_path / "pkg" / "m" / "a.stl")
    assert resolve_uri("meshes/b.stl", urdf, []) == str(tmp_path / "robots" / "meshes" / "b.stl")
    assert resolve_uri("file:///x/c.stl", urdf, []) == "/x/c.stl"
    with pytest.raises(DataFileError, match="package://pkg/none.stl not found"):
        resolve_uri("package://pkg/none.stl", urdf, [str(tmp_path)])
    assert visual_model(oc.robots.planar_arm(2)).ngeoms == 0  # no URDF: nothing to show
