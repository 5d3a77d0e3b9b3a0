"""Learned impedance: the LQT's time-varying feedback gains as task stiffness and damping.

Chapter section 4.1 and Fig. 12-13: the precisions ``Q_t`` a model learned from the
demonstrations weight the LQT (eq. 47), whose policy ``u_t = K_t (mu_t - x_t) + f_t``
(eq. 55-57) is, for a task-space double integrator with state ``x = [p, ṗ]``, a PD law with
full, time-varying gains ``K_t = [K_p,t, K_d,t]``: high precision gives a stiff task,
low precision a compliant one (minimal intervention). Handed to a whole-body task as
``ẍ = ẍ_ref + K_d (ẋ_ref - ẋ) + K_p (x_ref - x)`` it is the same law.
"""

from __future__ import annotations

import numpy as np

from ..control import Integrator, LQTSolution
from ..exceptions import InputError
from .task_map import TaskMap
from .task_reference import TaskReference


class LearnedImpedance:
    """A task-space policy from an LQT solution on a double integrator: its nominal
    trajectory, its optimal commands as feed-forward and its gains as impedance.

    With ``x*_t``, ``u*_t`` the LQT's optimal states and commands, the policy
    ``u_t = k_t - K_t x_t`` of the recursive solver (eq. 53-57) is exactly
    ``u_t = u*_t + K_t (x*_t - x_t)`` (because ``u*_t = k_t - K_t x*_t``), which equals the
    chapter's ``K_t (mu_t - x_t) + f_t`` of eq. (55). So the reference over LQT step ``t``
    is ``x*_t`` and the zero-order hold of ``u*_t`` (:class:`TaskReference`), with
    ``K_p = K_t[:, :d]``, ``K_d = K_t[:, d:]``, mapped into the task space by ``task_map``
    (``E K Eᵀ``). Task directions the controller does not cover (the normal of a writing
    plane) are held at the map's origin with ``normal_stiffness``. After the horizon the
    last state is held, at rest, with the last gains.

    Args:
        solution: an :class:`~occtrl.control.LQTSolution` with gains (recursive or
            augmented method) on an :class:`~occtrl.control.Integrator` of order 2.
        task_map: from the LQT's coordinates (d,) to the task's (D,); default identity.
        normal_stiffness: stiffness (1/s²) along the task directions outside the map.
        normal_damping: damping (1/s) there; default critical, ``2 sqrt(normal_stiffness)``.

    Call it as ``reference = impedance(t, x)`` (t in seconds from the start of the
    horizon, x the measured task state [p, ṗ] (2D,), not needed by this open policy).

    Raises:
        InputError: a batch (gain-less) solution, a system that is not a double
            integrator, a map of the wrong dimension, a negative stiffness.
    """

    def __init__(self, solution: LQTSolution, task_map: TaskMap | None = None, normal_stiffness: float = 100.0,
                 normal_damping: float | None = None) -> None:  # fmt: skip
        if not isinstance(solution, LQTSolution):
            raise InputError(f"LearnedImpedance: expected an LQTSolution, got {type(solution).__name__}")
        if solution.K is None:
            raise InputError("LearnedImpedance: the solution has no feedback gains (batch method); use method='recursive'")
        system = solution.system
        if not isinstance(system, Integrator) or system.order != 2:
            raise InputError(f"LearnedImpedance: the LQT must run on a double integrator (Integrator order 2), got {system!r}")
        d = system.dim
        task_map = TaskMap.identity(d) if task_map is None else task_map
        if task_map.dim != d:
            raise InputError(f"LearnedImpedance: task_map covers {task_map.dim} controller dimensions, the LQT has {d}")
        if not (np.isfinite(normal_stiffness) and normal_stiffness >= 0):
            raise InputError(f"LearnedImpedance: normal_stiffness must be >= 0, got {normal_stiffness!r}")
        kn = float(normal_stiffness)
        dn = 2.0 * np.sqrt(kn) if normal_damping is None else float(normal_damping)
        if not (np.isfinite(dn) and dn >= 0):
            raise InputError(f"LearnedImpedance: normal_damping must be >= 0, got {normal_damping!r}")
        self.solution, self.task_map, self.dt = solution, task_map, float(system.dt)
        self.T = solution.T
        N = task_map.complement
        x, u, K = solution.x, solution.u, solution.K
        self.positions = task_map.position(x[:, :d])  # (T, D)
        self.velocities = task_map.vector(x[:, d:])
        self.accelerations = task_map.vector(u)  # (T-1, D)
        self.stiffness = task_map.gain(K[:, :, :d]) + kn * (N @ N.T)  # (T-1, D, D)
        self.damping = task_map.gain(K[:, :, d:]) + dn * (N @ N.T)
        for a in (self.positions, self.velocities, self.accelerations, self.stiffness, self.damping):
            a.setflags(write=False)
        self._precision = solution.reference.select(system.position_dims()).Q  # marginal (T, d, d)

    @property
    def duration(self) -> float:
        """Seconds covered by the LQT's horizon, ``(T - 1) dt``."""
        return (self.T - 1) * self.dt

    def step_at(self, t: float) -> int:
        """LQT step whose interval holds ``t`` (seconds), ``T - 1`` after the horizon."""
        if not np.isfinite(t) or t < -1e-9:
            raise InputError(f"LearnedImpedance: time must be >= 0 s, got {t!r}")
        return min(max(int(np.floor(t / self.dt + 1e-9)), 0), self.T - 1)

    def __call__(self, t: float, x: np.ndarray | None = None) -> TaskReference:
        j = self.step_at(t)
        if j >= self.T - 1:  # hold the last state at rest
            return TaskReference(j * self.dt, np.inf, self.positions[-1], None, None, self.stiffness[-1], self.damping[-1])
        return TaskReference(j * self.dt, (j + 1) * self.dt, self.positions[j], self.velocities[j], self.accelerations[j],
                             self.stiffness[j], self.damping[j])  # fmt: skip

    def command(self, t: float, x: np.ndarray) -> np.ndarray:
        """Task acceleration (D,) the impedance asks for at ``t`` from the task state
        ``x = [p, ṗ]`` (2D,): at ``t = j dt`` and on the map, the LQT's ``u_j`` mapped."""
        D = self.task_map.task_dim
        x = np.asarray(x, float)
        if x.shape != (2 * D,):
            raise InputError(f"LearnedImpedance.command: expected a task state of shape ({2 * D},), got {x.shape}")
        return self(t).command(t, x[:D], x[D:])

    def precision_directions(self, step: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Directions (D,) of lowest and highest learned position precision at ``step``
        (highest and lowest learned variance: eigenvectors of the reference's marginal
        position precision, the inverse of the position covariance), and the two
        precisions (controller units⁻²)."""
        if not 0 <= step < self.T:
            raise InputError(f"LearnedImpedance.precision_directions: step {step} outside 0 .. {self.T - 1}")
        w, V = np.linalg.eigh(self._precision[step])
        E = self.task_map.basis
        return E @ V[:, 0], E @ V[:, -1], w[[0, -1]]

    def __repr__(self) -> str:
        return f"LearnedImpedance(T={self.T}, dt={self.dt:g}, {self.task_map!r})"
