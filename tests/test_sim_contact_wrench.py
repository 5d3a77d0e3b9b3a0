"""Sole wrenches against a closed form: a box resting on the ground."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from occtrl.sim import ground_pairs, sole_wrenches


def resting_box(mass=2.0, half=(0.1, 0.05, 0.02)):
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1])
    body = spec.worldbody.add_body(name="box", pos=[0.3, -0.2, half[2]])
    body.add_freejoint()
    body.add_geom(name="box", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(half), mass=mass)
    m = spec.compile()
    d = mujoco.MjData(m)
    for _ in range(2000):  # settle
        mujoco.mj_step(m, d)
    return m, d


def test_box_at_rest_carries_its_weight():
    m, d = resting_box()
    ground, box = m.geom("ground").id, m.geom("box").id
    bottom = d.xpos[1] - np.array([0.0, 0.0, 0.02])
    pairs = ground_pairs(m.ngeom, ground, np.array([-1, 0]) if box == 1 else np.array([0, -1]))
    W = sole_wrenches(m, d, pairs, bottom[None])[0]
    mg = 2.0 * 9.81
    np.testing.assert_allclose(W[:3], [0.0, 0.0, mg], atol=1e-6 * mg)
    np.testing.assert_allclose(W[3:], 0.0, atol=1e-6)  # about the bottom-face centre: no moment
    offset = np.array([0.05, 0.02, 0.0])  # about another point: r x f
    W2 = sole_wrenches(m, d, pairs, (bottom + offset)[None])[0]
    np.testing.assert_allclose(W2[3:], np.cross(-offset, W[:3]), atol=1e-6)
    assert sole_wrenches(m, d, ground_pairs(m.ngeom, ground, np.array([-1, -1])), bottom[None]) == pytest.approx(np.zeros((1, 6)))
    # the sign: the same contact seen with the box as geom1 gives the same force on the box
    flipped = ground_pairs(m.ngeom, ground, np.array([-1, 0]))
    flipped[1][:] = -flipped[1]
    np.testing.assert_allclose(sole_wrenches(m, d, flipped, bottom[None])[0, :3], -W[:3])


def two_boxes(cone: int):
    """Two boxes resting on the ground, pushed sideways so the friction works (cone:
    mjCONE_PYRAMIDAL 0 or mjCONE_ELLIPTIC 1, condim 6 for the second)."""
    spec = mujoco.MjSpec()
    spec.option.cone = cone
    spec.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1])
    for i, (x, condim) in enumerate(((0.3, 3), (-0.4, 6))):
        body = spec.worldbody.add_body(name=f"box{i}", pos=[x, 0.1 * i, 0.02])
        body.add_freejoint()
        body.add_geom(name=f"box{i}", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.1, 0.05, 0.02], mass=1.0 + i, condim=condim)
    m = spec.compile()
    d = mujoco.MjData(m)
    for _ in range(500):
        d.xfrc_applied[1:, :2] = [3.0, -2.0]  # under the friction limit: the boxes stick
        mujoco.mj_step(m, d)
    mujoco.mj_forward(m, d)
    return m, d


@pytest.mark.parametrize("cone", [0, 1])
def test_one_sole_among_other_contacts_matches_mj_contact_force(cone):
    """Only the first box is a sole: its wrench (gathered from a mixed contact list) equals the
    sum over its contacts of mj_contactForce rotated to the world, r x f about the origin."""
    m, d = two_boxes(cone)
    ground, box0, box1 = m.geom("ground").id, m.geom("box0").id, m.geom("box1").id
    sole_of_geom = np.full(m.ngeom, -1)
    sole_of_geom[box0] = 0
    pairs = ground_pairs(m.ngeom, ground, sole_of_geom)
    origin = d.xpos[1] + np.array([0.01, -0.02, -0.02])
    W = sole_wrenches(m, d, pairs, origin[None])[0]
    expected, f6, used = np.zeros(6), np.zeros(6), 0
    for i in range(d.ncon):
        c = d.contact[i]
        if box0 not in (c.geom1, c.geom2):
            continue
        mujoco.mj_contactForce(m, d, i, f6)
        frame = c.frame.reshape(3, 3)
        sign = 1.0 if c.geom2 == box0 else -1.0
        f = sign * frame.T @ f6[:3]
        expected[:3] += f
        expected[3:] += np.cross(c.pos - origin, f) + sign * frame.T @ f6[3:]
        used += 1
    assert used >= 1 and any(box1 in (d.contact[i].geom1, d.contact[i].geom2) for i in range(d.ncon))
    np.testing.assert_allclose(W, expected, rtol=1e-9, atol=1e-9)
    assert W[2] == pytest.approx(9.81, rel=1e-3)  # the box's weight
    np.testing.assert_allclose(W[:2], [-3.0, 2.0], rtol=1e-3)  # friction holds the push
