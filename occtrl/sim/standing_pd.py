"""The plant's reference standing controller: joint PD about a pose plus the static torques
that hold that pose on two flat feet. A test of the plant, not a balance controller."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..exceptions import InputError
from ..robots import Robot


def static_torques(robot: Robot, q: np.ndarray, feet: tuple[str, ...] = ("left_foot", "right_foot")) -> tuple[np.ndarray, np.ndarray]:
    """Joint torques that hold ``q`` still with the feet on the ground, and the sole wrenches.

    Solves the floating-base rows of ``g(q) = Sᵀτ + J_cᵀ f`` for the contact wrenches
    ``f`` of least norm (6 equations, 6 per foot unknowns; wrenches about the sole frame
    origins, world axes), then ``τ = g_a - J_caᵀ f``. Rigid feet make the split of the
    weight between them indeterminate; least norm shares it.

    Args:
        robot: the robot (Pinocchio model).
        q: configuration (nq,).
        feet: frames in contact.

    Returns:
        tau (nv - 6,) N·m, and wrenches (n_feet, 6): force (N), torque (N·m).
    """
    model, data = robot.model, robot.model.createData()
    g = pin.computeGeneralizedGravity(model, data, q)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    J = np.vstack([pin.getFrameJacobian(model, data, robot.frame_id(f), pin.LOCAL_WORLD_ALIGNED) for f in feet])
    f = np.linalg.lstsq(J[:, :6].T, g[:6], rcond=None)[0]
    residual = np.abs(J[:, :6].T @ f - g[:6]).max()
    if residual > 1e-8 * max(1.0, np.abs(g[:6]).max()):
        raise InputError(f"{robot.name}: the feet {feet} cannot hold the robot's weight at this pose (residual {residual:.3g})")
    return g[6:] - J[:, 6:].T @ f, f.reshape(len(feet), 6)


class StandingPD:
    """``tau = tau_static + Kp (q_ref - q) - Kd v`` on the actuated joints.

    Stiffness in proportion to each joint's strength, ``Kp = effort / angle`` (a joint
    reaches its effort limit ``angle`` away from the reference, plus the static torque),
    and damping from the inertia a joint's torque sees, ``m_i = 1 / (M⁻¹)_ii`` at ``q_ref``
    (the robot in the air: the lightest it gets), ``Kd = 2 ζ sqrt(Kp m_i)``. Light distal
    joints are kept within what a zero-order hold of ``dt`` holds: ``Kp ≤ (0.3 / dt)² m_i``,
    ``Kd ≤ 0.5 m_i / dt``.

    Args:
        robot: the plant's twin robot.
        q_ref: the pose to hold (nq,), default ``robot.q0``.
        angle: radians (> 0) from the reference at which the PD alone reaches the effort limit.
        damping: damping ratio ``ζ`` (>= 0).
        dt: the plant's time step in seconds (for the caps).

    Call it as ``tau = controller(t, x)`` with ``x = [q, v]`` (nq + nv,).
    """

    def __init__(self, robot: Robot, q_ref: np.ndarray | None = None, angle: float = 0.1, damping: float = 1.0, dt: float = 1e-3) -> None:
        if not (angle > 0 and damping >= 0 and dt > 0):
            raise InputError(f"StandingPD: expected angle > 0 rad, damping >= 0, dt > 0 s, got {angle!r}, {damping!r}, {dt!r}")
        self.robot = robot
        self.q_ref = np.array(robot.q0 if q_ref is None else q_ref, dtype=float)
        self.tau_static, self.wrenches = static_torques(robot, self.q_ref)
        inertia = 1.0 / np.diag(pin.computeMinverse(robot.model, robot.model.createData(), self.q_ref))[6:]  # (ABA: no inverse formed)
        effort = np.array(robot.model.effortLimit[6:], dtype=float)
        effort[~(effort > 0)] = 0.0
        self.kp = np.minimum(effort / angle, (0.3 / dt) ** 2 * inertia)
        self.kd = np.minimum(2 * damping * np.sqrt(self.kp * inertia), 0.5 * inertia / dt)
        self._nq = robot.nq

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        q, v = x[7 : self._nq], x[self._nq + 6 :]
        return self.tau_static + self.kp * (self.q_ref[7:] - q) - self.kd * v
