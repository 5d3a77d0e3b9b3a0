"""Pose of a frame (6-D), or any subset of its position / orientation coordinates."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from ...exceptions import InputError
from ...robots.robot import Robot
from ..robot_state import RobotState
from ._targets import split_target
from .task import Task

_MASKS = {
    "pose": (1, 1, 1, 1, 1, 1),
    "position": (1, 1, 1, 0, 0, 0),
    "orientation": (0, 0, 0, 1, 1, 1),
}


def pose_error_jacobian(
    p: np.ndarray, R: np.ndarray, J_local: np.ndarray, p_target: np.ndarray, R_target: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Error (6,) and Jacobian (6, nv) of a pose (p, R) with body Jacobian J_local [v; w].

    e = [p - p*, log3(R*^T R)]: position in world axes (m), orientation in the frame's
    own axes (rad); J = [R J_v, Jlog3(R*^T R) J_w] (d log3 / dt = Jlog3 w_body).
    """
    R_err = R_target.T @ R
    e = np.empty(6)
    e[:3] = p - p_target
    e[3:] = pin.log3(R_err)
    J = np.empty((6, J_local.shape[1]))
    J[:3] = R @ J_local[:3]
    J[3:] = pin.Jlog3(R_err) @ J_local[3:]
    return e, J


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` for 3-vectors (pinocchio's skew matrix: numpy's ``cross`` costs 20 times more)."""
    return pin.skew(a) @ b


def jlog3_rate(R_err: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``(d/dt Jlog3(R_err)) w`` (3,) while R_err turns at body rate w (rad/s).

    Pinocchio's ``Hlog3(R, w) w`` for rotations above 3 mrad; below, where it loses its
    digits (and is NaN at the identity: a held pose), the series of
    ``Jlog3 = I + [t]/2 + [t]^2/12 + O(t^3)`` with ``dt/dt = Jlog3 w`` (error < 4e-10 |w|^2,
    measured against finite differences).
    """
    th = pin.log3(R_err)
    if th @ th >= 9e-6:
        return pin.Hlog3(R_err, w) @ w
    td = pin.Jlog3(R_err) @ w
    return 0.5 * cross(td, w) + (cross(td, cross(th, w)) + cross(th, cross(td, w))) / 12.0


def pose_drift(R: np.ndarray, R_target: np.ndarray, V: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Drift (6,) of the pose error of :func:`pose_error_jacobian` for a frame with body twist
    ``V`` = [v; w] and body spatial acceleration ``a`` = [dv; dw] at zero joint acceleration.

    Position (world axes): the classical acceleration ``R (dv + w x v)``. Orientation:
    ``d/dt (Jlog3(R_err) w) = Jlog3 dw + (d Jlog3 / dt) w`` (:func:`jlog3_rate`).
    """
    R_err = R_target.T @ R
    v, w = V[:3], V[3:]
    out = np.empty(6)
    out[:3] = R @ (a[:3] + cross(w, v))
    out[3:] = pin.Jlog3(R_err) @ a[3:] + jlog3_rate(R_err, w)
    return out


def _frozen(value: np.ndarray | None) -> np.ndarray | None:
    """A read-only float copy of a target (None stays None): the IK copies a target into its
    own buffers only when it is a new array."""
    if value is None:
        return None
    out = np.array(value, dtype=float)
    out.flags.writeable = False
    return out


class FrameTask(Task):
    """Drive a frame to a target pose; without a target, hold the pose it has at the first step.

    Error ``e = [p - p*, log3(R*^T R)]`` (m, rad), restricted to the rows of ``mask``.

    Args:
        robot: the robot.
        frame: common name (``"right_hand"``) or URDF frame name.
        mask: ``"pose"`` (6-D), ``"position"``, ``"orientation"`` or six 0/1 flags over
            [x, y, z, rx, ry, rz].
        weight: scalar, diagonal or full precision over the masked rows (1/m^2, 1/rad^2).
        gain: fraction of the error removed per step, in (0, 1].
        lm_damping: Levenberg-Marquardt damping (see :class:`Task`); 1.0 keeps a hand that
            chases a target out of reach from chattering at the workspace boundary.

    Raises:
        UnknownNameError: unknown frame (lists close names).
    """

    fixed_dim = True  # its number of rows (the mask) never changes

    def __init__(
        self,
        robot: Robot,
        frame: str,
        mask: str | Any = "pose",
        weight: float | np.ndarray = 1.0,
        gain: float = 1.0,
        lm_damping: float = 0.0,
    ) -> None:
        super().__init__(weight, gain, lm_damping)
        self.frame = frame
        self.frame_id = robot.frame_id(frame)
        flags = _MASKS.get(mask) if isinstance(mask, str) else mask
        if flags is None:
            raise InputError(f"{type(self).__name__}: mask {mask!r} is not one of {list(_MASKS)} or six flags")
        m = np.asarray(flags, dtype=bool).reshape(-1)
        if m.shape != (6,) or not m.any():
            raise InputError(f"{type(self).__name__}: mask must have six flags, at least one set; got {flags!r}")
        self.mask = m
        self._rows = np.flatnonzero(m)
        self._position_only = not m[3:].any()
        self._full_rows = bool(m.all() or self._position_only)  # the rows the fast paths write
        self._orientation_only = bool(m[3:].all() and not m[:3].any())
        self.name = f"{type(self).__name__}({frame!r})"
        self._p_target: np.ndarray | None = None
        self._R_target: np.ndarray | None = None
        self._T_target: pin.SE3 | None = None

    @property
    def p_target(self) -> np.ndarray | None:
        """Target position (3,) in metres (None until set or captured; a read-only array:
        a new target is set, not written into the old one)."""
        return self._p_target

    @p_target.setter
    def p_target(self, value: np.ndarray | None) -> None:
        self._p_target, self._T_target = _frozen(value), None

    @property
    def R_target(self) -> np.ndarray | None:
        """Target rotation (3, 3) (None until set or captured; read-only)."""
        return self._R_target

    @R_target.setter
    def R_target(self, value: np.ndarray | None) -> None:
        self._R_target, self._T_target = _frozen(value), None

    def _target_se3(self) -> pin.SE3:
        """The target as a ``pinocchio.SE3`` (built once per change: SE3 algebra in C++ is
        cheaper than numpy on 3 x 3 matrices)."""
        if self._T_target is None:
            self._T_target = pin.SE3(self._R_target, self._p_target)
        return self._T_target

    @property
    def dim(self) -> int:
        return int(self._rows.size)

    def set_target(self, target: Any) -> None:
        """New target: ``pinocchio.SE3`` / (4, 4) pose, (3,) position (orientation target kept)
        or (3, 3) rotation (position target kept). Non-finite values raise ``InputError``."""
        p, R = split_target(target, self.name)  # copies of the caller's arrays
        if p is not None:
            p.flags.writeable = False
            self._p_target, self._T_target = p, None
        if R is not None:
            R.flags.writeable = False
            self._R_target, self._T_target = R, None

    @property
    def target(self) -> pin.SE3 | None:
        """Current target pose (None before the first step when none was set)."""
        if self.p_target is None or self.R_target is None:
            return None
        return pin.SE3(self.R_target, self.p_target)

    def _pose(self, state: RobotState) -> pin.SE3:
        """The pose the task drives (the frame's; a relative task's is relative)."""
        return state.placement(self.frame_id)

    def prepare(self, state: RobotState) -> None:
        if self._p_target is None or self._R_target is None:
            M = self._pose(state)
            if self.p_target is None:
                self.p_target = M.translation  # the setter copies
            if self.R_target is None:
                self.R_target = M.rotation

    def _full(self, state: RobotState) -> tuple[np.ndarray, np.ndarray]:
        self.prepare(state)
        M = state.placement(self.frame_id)
        J = state.local_jacobian(self.frame_id)
        return pose_error_jacobian(M.translation, M.rotation, J, self.p_target, self.R_target)

    def compute_error(self, state: RobotState) -> np.ndarray:
        return self._full(state)[0][self._rows]

    def compute_jacobian(self, state: RobotState) -> np.ndarray:
        return self._full(state)[1][self._rows]

    def compute_drift(self, state: RobotState) -> np.ndarray:
        self.prepare(state)
        M = state.placement(self.frame_id)
        V, a = state.frame_velocity(self.frame_id), state.frame_bias_acceleration(self.frame_id)
        if self._position_only:  # pose_drift's rows without the parts the mask drops
            return (M.rotation @ (a[:3] + cross(V[3:], V[:3])))[self._rows]
        if self._orientation_only:
            R_err = self.R_target.T @ M.rotation
            return pin.Jlog3(R_err) @ a[3:] + jlog3_rate(R_err, V[3:])
        return pose_drift(M.rotation, self.R_target, V, a)[self._rows]

    def write_rows(self, state: RobotState, A: np.ndarray, b: np.ndarray) -> None:
        if self._orientation_only and self._unit_weight and type(self)._full is FrameTask._full:
            # pose_error_jacobian's orientation rows alone: (Jlog3(R_err) J_w, -gain log3(R_err))
            self.prepare(state)
            M = state.placement(self.frame_id)
            R_err = self.R_target.T @ M.rotation
            np.matmul(pin.Jlog3(R_err), state.local_jacobian(self.frame_id)[3:], out=A)
            np.multiply(pin.log3(R_err), -self.gain, out=b)
            return
        if not self._plain:  # masked rows, weights, subclasses: the general path
            super().write_rows(state, A, b)
            return
        fid = self.frame_id
        M = state.data.oMf[fid]
        if self._position_only:  # world-aligned Jacobian: its linear rows are R J_v
            rows = self._rows
            A[...] = pin.getFrameJacobian(state.model, state.data, fid, pin.LOCAL_WORLD_ALIGNED)[rows]
            b[...] = (self._p_target - M.translation)[rows]
        else:
            np.subtract(self._p_target, M.translation, out=b[:3])
            J = state.local_jacobian(fid)
            np.matmul(M.rotation, J[:3], out=A[:3])
            R_err = self._target_se3().actInv(M).rotation  # R*' R
            np.matmul(pin.Jlog3(R_err), J[3:], out=A[3:])
            b[3:] = pin.log3(R_err)
            np.negative(b[3:], out=b[3:])
        if self.gain != 1.0:
            b *= self.gain

    @property
    def _plain(self) -> bool:
        """Unit weight, position rows (any of x, y, z) or the full pose, FrameTask's own kinematics."""
        return self._full_rows and self._unit_weight and type(self)._full is FrameTask._full

    def rows(self, state: RobotState) -> tuple[np.ndarray, np.ndarray]:
        # one pass for error and Jacobian; the orientation part only when it is asked for
        if self._position_only and type(self)._full is FrameTask._full:
            self.prepare(state)
            M = state.placement(self.frame_id)
            e = (M.translation - self.p_target)[self._rows]
            J = (M.rotation @ state.local_jacobian(self.frame_id)[:3])[self._rows]
        else:
            e, J = self._full(state)
            e, J = e[self._rows], J[self._rows]
        if self._unit_weight:
            return J, -self.gain * e
        S = self.weight_sqrt
        return S @ J, -self.gain * (S @ e)
