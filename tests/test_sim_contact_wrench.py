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
