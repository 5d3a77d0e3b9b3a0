"""FramePoints: positions as Pinocchio's placements, velocities as finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import occtrl as oc
from occtrl.loops import FramePoints


def test_positions_and_velocities():
    robot = oc.robots.load("talos")
    fp = FramePoints(robot, ["left_hand", "right_hand"])
    rng = np.random.default_rng(0)
    q = pin.integrate(robot.model, robot.q0, rng.normal(scale=0.2, size=robot.nv))
    v = rng.normal(size=robot.nv)
    p, pd = fp.measure(q, v)
    np.testing.assert_allclose(p[3:], robot.frame_placement(q, "right_hand").translation, atol=1e-14)
    h = 1e-6
    fd = (fp.measure(pin.integrate(robot.model, q, h * v))[0] - fp.measure(pin.integrate(robot.model, q, -h * v))[0]) / (2 * h)
    np.testing.assert_allclose(pd, fd, atol=1e-7)
    P, Pd = fp.along(np.array([q, q]), np.array([v, v]))
    np.testing.assert_allclose(P[1], p) and np.testing.assert_allclose(Pd[0], pd)
