"""contact_inverse_inertia against Pinocchio's constrained forward dynamics (KKT)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import occtrl as oc
from occtrl.loops import contact_inverse_inertia


def test_against_constrained_forward_dynamics():
    """The frame acceleration a unit force on it causes, feet held, at rest and without
    gravity: columns of Λ_c⁻¹ from pin.forwardDynamics with the contact Jacobians."""
    robot = oc.robots.load("talos")
    rng = np.random.default_rng(0)
    q = pin.integrate(robot.model, robot.q0, rng.normal(scale=0.1, size=robot.nv))
    L = contact_inverse_inertia(robot, q, "right_hand")
    model = robot.model.copy()
    model.gravity.setZero()
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    J = pin.getFrameJacobian(model, data, robot.frame_id("right_hand"), pin.LOCAL_WORLD_ALIGNED)[:3]
    Jc = np.vstack([pin.getFrameJacobian(model, data, robot.frame_id(f), pin.LOCAL) for f in ("left_foot", "right_foot")])
    v = np.zeros(robot.nv)
    for i in range(3):
        a = pin.forwardDynamics(model, data, q, v, J.T @ np.eye(3)[i], Jc, np.zeros(12))
        np.testing.assert_allclose(J @ a, L[:, i], rtol=1e-7, atol=1e-10)
    np.testing.assert_allclose(L, L.T, atol=1e-10)
    assert np.linalg.eigvalsh(L).min() > 0
