"""Keyframes from arrays: quaternions against Pinocchio, msgpack against u-msgpack and
meshcat's own Animation path (byte for byte)."""

import numpy as np
import pinocchio as pin
import pytest
import umsgpack  # meshcat's dependency: the reference packer
from meshcat.animation import Animation
from meshcat.commands import SetAnimation
from meshcat.path import Path

from occtrl.viz.keyframes import animation_command, continuous, packb, quaternions_xyzw


@pytest.mark.parametrize("obj", [None, True, False, 0, 127, 128, 255, 256, 65535, 65536, 2**32, 2**40, -1, -32, -33, -129,
                                 -40000, -2**40, 1.5, -0.0, "", "x" * 31, "x" * 32, "é" * 200, "y" * 70000,
                                 list(range(20)), {"a": [1, {"b": 2.0}]}, {str(i): i for i in range(20)}])
def test_packb_equals_umsgpack(obj):
    assert packb(obj) == umsgpack.packb(obj)


def test_animation_command_equals_meshcats_animation():
    rng = np.random.default_rng(0)
    T = 300  # keyframe times cross the 1-, 2- and 3-byte integer encodings
    tracks = {"/meshcat/robot/a": {"position": rng.normal(size=(T, 3)), "quaternion": rng.normal(size=(T, 4))},
              "/meshcat/markers/com": {"position": rng.normal(size=(T, 3))}}
    anim = Animation(default_framerate=25.0)
    root = type("Root", (), {"path": Path(("meshcat",))})()
    for t in range(T):
        frame = anim.at_frame(root, t)
        for node, props in tracks.items():
            clip = frame
            for part in node.split("/")[2:]:
                clip = clip[part]
            for prop, v in props.items():
                clip.set_property(prop, "vector3" if prop == "position" else "quaternion", [float(x) for x in v[t]])
    ref = umsgpack.packb(SetAnimation(anim, play=True, repetitions=3).lower())
    assert animation_command(tracks, 25.0, repetitions=3) == ref


def test_quaternions_of_scaled_and_mirrored_transforms():
    rng = np.random.default_rng(1)
    R = np.stack([pin.Quaternion(*rng.normal(size=4)).normalized().toRotationMatrix() for _ in range(500)])
    R[:4] = [np.eye(3), np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0])]  # each branch
    scale = rng.uniform(0.5, 2.0, size=(500, 3))
    scale[::2, 1] *= -1  # mirrored, as Talos's scale="1 -1 1"
    M = np.zeros((500, 4, 4))
    M[:, :3, :3] = R * scale[:, None, :]
    M[:, 3, 3] = 1.0
    q = quaternions_xyzw(M)
    assert q.shape == (500, 4) and np.allclose(np.linalg.norm(q, axis=1), 1.0)
    for m, qi in zip(M, q):  # three.js's split: normalized columns, the first negated if det < 0
        L = m[:3, :3]
        s = np.linalg.norm(L, axis=0)
        if np.linalg.det(L) < 0:
            s[0] = -s[0]
        ref = pin.Quaternion(L / s)
        x, y, z, w = qi
        np.testing.assert_allclose(pin.Quaternion(w, x, y, z).toRotationMatrix(), ref.toRotationMatrix(), atol=1e-12)


def test_continuous_keeps_rotations_and_hemisphere():
    rng = np.random.default_rng(2)
    q = rng.normal(size=(50, 3, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    c = continuous(q)
    assert np.allclose(np.abs(np.sum(c * q, axis=-1)), 1.0)  # +-q: the same rotation
    assert np.all(np.sum(c[1:] * c[:-1], axis=-1) >= 0)
