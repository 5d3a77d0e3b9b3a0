import numpy as np
import pinocchio as pin
import pytest

import occtrl as oc
from occtrl.exceptions import UnknownNameError

EXPECTED = {"talos": (39, 38), "g1": (36, 35), "icub": (36, 35), "romeo": (62, 61), "simple_humanoid": (36, 35), "panda": (9, 9)}


@pytest.mark.parametrize("name", list(EXPECTED))
def test_load_sizes_frames_reference_pose(name):
    oc.robots.registry._load_model.cache_clear()  # (load time: scripts/bench_robots.py)
    r = oc.robots.load(name)
    assert (r.nq, r.nv) == EXPECTED[name]
    # the model is the URDF's, as Pinocchio builds it directly from the file
    spec = oc.robots.SPECS[name]
    direct = pin.buildModelFromUrdf(str(r.urdf), *([pin.JointModelFreeFlyer()] if spec.floating_base else []))
    assert list(r.model.names) == list(direct.names)
    for a, b in zip(r.model.inertias, direct.inertias):
        np.testing.assert_array_equal(a.toDynamicParameters(), b.toDynamicParameters())
    for a, b in zip(r.model.jointPlacements, direct.jointPlacements):
        np.testing.assert_array_equal(a.homogeneous, b.homogeneous)
    np.testing.assert_array_equal(r.model.effortLimit, direct.effortLimit)
    assert r.floating_base == (name != "panda")
    for common in r.frames:
        fid = r.frame_id(common)
        assert 0 <= fid < r.model.nframes
    if name != "panda":
        assert set(oc.robots.COMMON_FRAMES) <= set(r.frames)
        # standing on the ground: lowest foot frame at z = 0
        z = [r.frame_placement(r.q0, f).translation[2] for f in ("left_foot", "right_foot")]
        assert min(z) == pytest.approx(0.0, abs=1e-9)
    assert r.within_limits(r.q0)
    assert np.all(np.isfinite(r.lower[7 if r.floating_base else 0 :]))


def test_talos_half_sitting_from_srdf():
    r = oc.robots.load("talos")
    m = pin.buildModelFromUrdf(str(r.urdf), pin.JointModelFreeFlyer())
    pin.loadReferenceConfigurations(m, str(oc.robots.robots_dir() / "talos_data/srdf/talos.srdf"), False)
    np.testing.assert_allclose(r.q0[7:], m.referenceConfigurations["half_sitting"][7:])


def test_each_load_is_independent():
    a, b = oc.robots.load("panda"), oc.robots.load("panda")
    a.model.lowerPositionLimit[0] = -123.0
    assert b.model.lowerPositionLimit[0] != -123.0
    with pytest.raises(ValueError):
        a.q0[0] = 1.0


def test_unknown_names():
    with pytest.raises(UnknownNameError, match="talos"):
        oc.robots.load("tallos")
    r = oc.robots.load("talos")
    with pytest.raises(UnknownNameError, match="did you mean"):
        r.frame_id("right_hnd")


def test_clamp_and_geometry_lazy():
    r = oc.robots.load("simple_humanoid")
    q = r.q0.copy()
    q[10] = 99.0
    assert not r.within_limits(q)
    assert r.within_limits(r.clamp(q))
    assert q[10] == 99.0
    talos = oc.robots.load("talos")
    assert "visual_model" not in vars(talos)  # meshes load on first use only
    assert talos.visual_model.ngeoms > 0


def test_names_that_are_not_strings_and_bad_arm_sizes_are_named():
    # issue 15 (catalogue): load(None) failed inside difflib, a dict frame name was
    # "unhashable", planar_arm(None) / (2.5) / (-1) gave raw TypeErrors, 10**9 links looped
    import numpy as np

    from occtrl.exceptions import InputError

    for name in (None, 3, {"a": 1}):
        with pytest.raises(InputError, match="robot name must be a string"):
            oc.robots.load(name)
    arm = oc.robots.planar_arm(2)
    with pytest.raises(InputError, match="frame name must be a string"):
        arm.frame_name({"a": 1})
    for kw in (dict(n_links=None), dict(n_links=2.5), dict(n_links=-1), dict(n_links=10**9), dict(length=np.nan),
               dict(length="abc"), dict(mass=0.0)):
        with pytest.raises(InputError, match=next(iter(kw))):
            oc.robots.planar_arm(**kw)
