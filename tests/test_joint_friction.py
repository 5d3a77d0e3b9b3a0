"""JointFriction: the URDF's damping and friction, the look-ahead, the band."""

from __future__ import annotations

import numpy as np
import pytest

import occtrl as oc
from occtrl.exceptions import InputError
from occtrl.loops import JointFriction


def test_compensation_formula_on_talos():
    robot = oc.robots.load("talos")
    jf = JointFriction(robot, lookahead=0.05, band=0.05)
    assert jf.active
    m = robot.model
    rng = np.random.default_rng(0)
    v, dv = rng.normal(scale=0.05, size=(2, robot.nv))
    want = np.array(m.damping[6:]) * v[6:] + np.array(m.friction[6:]) * np.clip((v[6:] + 0.05 * dv[6:]) / 0.05, -1, 1)
    np.testing.assert_allclose(jf.torque(v, dv), want)
    assert not jf.torque(np.zeros(robot.nv), np.zeros(robot.nv)).any()  # at rest, nothing asked: friction holds
    fast = jf.torque(np.full(robot.nv, 1.0), np.zeros(robot.nv))
    np.testing.assert_allclose(fast, np.array(m.damping[6:]) + np.array(m.friction[6:]))  # saturated
    with pytest.raises(InputError, match="lookahead"):
        JointFriction(robot, lookahead=-1.0)
