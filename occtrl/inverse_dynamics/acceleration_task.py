"""A kinematic task of occtrl.ik driven at acceleration level by a PD reference (task impedance)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._validation import finite_array
from ..exceptions import InputError
from ..ik.robot_state import RobotState
from ..ik.tasks import Task


def _gain(value: Any, dim: int, name: str) -> np.ndarray:
    """A gain as a (dim,) diagonal or a full (dim, dim) matrix (copied, finite)."""
    g = finite_array(value, name)
    if g.ndim == 0:
        g = np.full(dim, float(g))
    if g.shape not in ((dim,), (dim, dim)):
        raise InputError(f"{name}: expected a scalar, ({dim},) or ({dim}, {dim}), got shape {g.shape}")
    if g.ndim == 1 and (g < 0).any():
        raise InputError(f"{name}: diagonal gains must be >= 0, got {g.tolist()}")
    return g


def critical_damping(stiffness: np.ndarray) -> np.ndarray:
    """``K_d = 2 sqrt(K_p)``: diagonal gains elementwise, a full symmetric positive
    semi-definite K_p by its eigen decomposition (each mode critically damped)."""
    if stiffness.ndim == 1:
        return 2.0 * np.sqrt(stiffness)
    if not np.allclose(stiffness, stiffness.T, atol=1e-10 * max(1.0, np.abs(stiffness).max())):
        raise InputError("AccelerationTask: a non-symmetric stiffness needs an explicit damping")
    lam, V = np.linalg.eigh(0.5 * (stiffness + stiffness.T))
    if lam.min() < -1e-9 * max(1.0, lam.max()):
        raise InputError(f"AccelerationTask: stiffness is not positive semi-definite (eigenvalue {lam.min():.3g}); give a damping")
    return (V * (2.0 * np.sqrt(np.clip(lam, 0.0, None)))) @ V.T


class AccelerationTask:
    """``J v̇ = a_des - J̇v`` with ``a_des = ẍ_ref + K_d (ẋ_ref - ẋ) + K_p (x_ref - x)``.

    The wrapped :class:`~occtrl.ik.Task` gives the error ``e = x - x_ref`` (its
    ``compute_error``, target set by its ``set_target``), the Jacobian ``J`` (``ẋ = J v``
    for a fixed target) and the drift ``J̇v`` (``compute_drift``). With the reference
    velocity ``ẋ_ref`` and acceleration ``ẍ_ref`` (feed-forward, in the error's coordinates)
    the desired error dynamics ``ë = -K_p e - K_d ė`` give the rows

        S J v̇ = S (ẍ_ref - K_d (J v - ẋ_ref) - K_p e - J̇v)

    weighted within their level by ``S`` (``Sᵀ S`` = the task's weight). For positions (a
    frame's, the centre of mass, joint angles) ``ė = J v - ẋ_ref`` is exact; for an
    orientation error (log3) with a moving target the feed-forward is a first-order one.

    Args:
        task: an equality task of :mod:`occtrl.ik.tasks` (FrameTask, ComTask, PostureTask ...).
        stiffness: K_p, 1/s²: scalar, diagonal (dim,) or full (dim, dim) (e.g. the LQT's
            time-varying feedback gain: need not be symmetric).
        damping: K_d, 1/s, same forms; default critical damping ``2 sqrt(K_p)``.

    Raises:
        InputError: an inequality task, a task without drift, bad gains.
    """

    def __init__(self, task: Task, stiffness: Any = 100.0, damping: Any = None) -> None:
        if not isinstance(task, Task):
            raise InputError(f"AccelerationTask: expected an occtrl.ik Task, got {type(task).__name__}")
        if not task.equality:
            raise InputError(f"AccelerationTask: {task.name} is an inequality task; the inverse dynamics takes equality tasks "
                             "(contact wrench cones and limits are its hard rows)")  # fmt: skip
        if type(task).compute_drift is Task.compute_drift:
            raise InputError(f"AccelerationTask: {task.name} has no drift term J'v (compute_drift)")
        self.task = task
        self.name = f"AccelerationTask({task.name})"
        self.velocity = np.zeros(task.dim)
        self.acceleration = np.zeros(task.dim)
        self._J = np.zeros((task.dim, 0))  # the task's rows, written in place (sized on first use)
        self._b = np.zeros(task.dim)
        self.set_gains(stiffness, damping)

    @property
    def dim(self) -> int:
        return self.task.dim

    def set_gains(self, stiffness: Any, damping: Any = None) -> None:
        """Stiffness K_p (1/s²) and damping K_d (1/s): scalars, (dim,) or (dim, dim);
        ``damping=None`` is critical damping (needs a symmetric positive semi-definite K_p)."""
        kp = _gain(stiffness, self.dim, f"{self.name} stiffness")
        kd = critical_damping(kp) if damping is None else _gain(damping, self.dim, f"{self.name} damping")
        self.stiffness, self.damping = kp, kd

    def set_reference(self, target: Any = None, velocity: Any = None, acceleration: Any = None) -> None:
        """Reference: ``target`` (passed to the task's ``set_target``; None keeps it),
        ``velocity`` ẋ_ref and ``acceleration`` ẍ_ref (dim,) in the error's coordinates
        (None: zero)."""
        if target is not None:
            self.task.set_target(target)
        d = self.dim
        self.velocity = np.zeros(d) if velocity is None else self._vector(velocity, "velocity")
        self.acceleration = np.zeros(d) if acceleration is None else self._vector(acceleration, "acceleration")

    def _vector(self, value: Any, what: str) -> np.ndarray:
        if type(value) is np.ndarray and value.shape == (self.dim,) and value.dtype == np.float64 and np.isfinite(value).all():
            return value.copy()  # the per-step case; anything else takes the checks that name what is wrong
        v = finite_array(value, f"{self.name} reference {what}").reshape(-1)
        if v.shape != (self.dim,):
            raise InputError(f"{self.name}: reference {what} must have shape ({self.dim},), got {np.shape(value)}")
        return v

    def rows(self, state: RobotState) -> tuple[np.ndarray, np.ndarray, float]:
        """``(S J, S (a_des - J̇v), |e|)`` at ``state`` (which holds q and v): rows (dim, nv)
        (a buffer of this task, valid until its next call), right-hand side (dim,) in the
        task's acceleration units, and the error norm."""
        t = self.task
        t.prepare(state)
        w = t.weight
        unit = isinstance(w, (int, float)) and float(w) == 1.0
        if unit:  # one kinematics pass: the task's own rows are (J, -gain e) at unit weight
            if self._J.shape != (t.dim, state.nv):
                self._J, self._b = np.zeros((t.dim, state.nv)), np.zeros(t.dim)
            J, b = self._J, self._b
            t.write_rows(state, J, b)
            e = b * (-1.0 / t.gain)
        else:
            e = t.compute_error(state)
            J = t.compute_jacobian(state)
        edot = J @ state.v
        edot -= self.velocity
        kp, kd = self.stiffness, self.damping
        b = self.acceleration - t.compute_drift(state)
        b -= kp * e if kp.ndim == 1 else kp @ e
        b -= kd * edot if kd.ndim == 1 else kd @ edot
        enorm = math.sqrt(e @ e)
        if unit:
            return J, b, enorm
        S = t.weight_sqrt
        return S @ J, S @ b, enorm

    def __repr__(self) -> str:
        return f"{self.name}(dim={self.dim})"
