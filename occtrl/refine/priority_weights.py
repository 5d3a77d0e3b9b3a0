"""Time-varying soft task priorities learned by stochastic search (chapter section 4.4).

Following Modugno et al. (the chapter's ref. [66], "Learning soft task priorities for control
of redundant robots", ICRA 2016): the priority of one task over another is a function of
time encoded by radial basis functions (eq. 7-8) and squashed into [0, 1],

    alpha(t) = sigmoid( sum_k phi_k(t) theta_k ),

and theta is searched with CMA-ES on the cost of whole rollouts. The priority drives the IK's
generalized projector (Liu et al., ref. [60]; :func:`occtrl.ik.generalized_projector`):
alpha = 1 is a strict priority of task A over task B, alpha = 0 lets B ignore A (B then
dominates), values in between project B partially into A's nullspace.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .._validation import as_array, check_finite
from ..exceptions import InputError
from ..ik.ik import IK
from ..ik.robot_state import RobotState
from ..ik.tasks.task import Task
from ..models.basis import RadialBasis, widths_from_overlap


class PriorityProfile:
    """RBF-parameterized priority profile ``alpha(t) = sigmoid(Phi(t) theta)`` in [0, 1].

    Args:
        n_basis: number K of normalized RBFs (eq. 8), centred at regular times over the motion.
        n_steps: samples T of the motion.
        overlap: value of an RBF at its neighbour's centre, in (0, 1).

    Attributes:
        Phi: design matrix (T, K) of the normalized RBFs.
    """

    def __init__(self, n_basis: int, n_steps: int, overlap: float = 0.5) -> None:
        if int(n_basis) != n_basis or n_basis < 1:
            raise InputError(f"n_basis must be a positive integer, got {n_basis}")
        if int(n_steps) != n_steps or n_steps < 2:
            raise InputError(f"n_steps must be an integer >= 2, got {n_steps}")
        self.n_basis, self.n_steps = int(n_basis), int(n_steps)
        s = np.linspace(0.0, 1.0, self.n_steps)
        c = np.linspace(0.0, 1.0, self.n_basis)
        w = widths_from_overlap(c, overlap) if self.n_basis > 1 else np.array([1.0])
        self.Phi = RadialBasis(c, w, normalized=True)(s)

    def __call__(self, theta: np.ndarray) -> np.ndarray:
        """Priorities (T,) for parameters (K,), or (B, T) for a batch (B, K)."""
        th = as_array(theta, "theta")
        if th.shape[-1] != self.n_basis or th.ndim > 2:
            raise InputError(f"theta: expected ({self.n_basis},) or (B, {self.n_basis}), got {th.shape}")
        check_finite(th, "theta")
        z = th @ self.Phi.T
        # sigmoid without overflow for large |z|
        return np.where(z >= 0, 1.0 / (1.0 + np.exp(-np.abs(z))), np.exp(-np.abs(z)) / (1.0 + np.exp(-np.abs(z))))


class ConflictingTasksCost:
    """Cost of a priority profile between two conflicting IK tasks, for :func:`~occtrl.refine.optimize`.

    The motion is rolled out with :class:`occtrl.ik.IK` in nullspace mode, levels
    ``[task_a], [task_b]`` (plus optional fixed levels on top), the priority of A over B set at
    every step to ``alpha(t)``. The cost weights the squared task errors over time,

        J(theta) = sum_t [ wa_t ||e_A(t)||^2 + wb_t ||e_B(t)||^2 ],

    with ``wa``, ``wb`` saying when each task matters (e.g. A must be reached at mid-motion,
    B at the end: the preferred priority switches).

    Args:
        ik: an :class:`~occtrl.ik.IK` in nullspace mode whose last two levels are A then B.
        task_a, task_b: the two tasks (their targets are set per step from the next args).
        targets_a, targets_b: per step targets (T, ...) or None (fixed targets).
        weights_a, weights_b: wa_t, wb_t (T,) >= 0, in 1/[task units]^2.
        q0: start configuration (nq,).
        dt: IK step in s.
        profile: the :class:`PriorityProfile` (T steps).
    """

    def __init__(self, ik: IK, task_a: Task, task_b: Task, targets_a: Sequence | None, targets_b: Sequence | None,
                 weights_a: np.ndarray, weights_b: np.ndarray, q0: np.ndarray, dt: float,
                 profile: PriorityProfile) -> None:
        if ik.mode != "nullspace":
            raise InputError("ConflictingTasksCost: the IK must be in nullspace mode (continuous priorities)")
        L = len(ik.levels)
        if L < 2 or ik.levels[L - 2] != [task_a] or ik.levels[L - 1] != [task_b]:
            raise InputError("ConflictingTasksCost: the IK's last two levels must be [task_a] then [task_b]")
        self.ik, self.task_a, self.task_b = ik, task_a, task_b
        self.T = profile.n_steps
        self.wa = as_array(weights_a, "weights_a", ndim=1)
        self.wb = as_array(weights_b, "weights_b", ndim=1)
        for name, w in (("weights_a", self.wa), ("weights_b", self.wb)):
            if w.shape != (self.T,) or not np.all(np.isfinite(w)) or (w < 0).any():
                raise InputError(f"{name}: expected ({self.T},) finite values >= 0, got shape {w.shape}")
        for name, tg in (("targets_a", targets_a), ("targets_b", targets_b)):
            if tg is not None and len(tg) != self.T:
                raise InputError(f"{name}: expected {self.T} targets, got {len(tg)}")
        self.targets_a, self.targets_b = targets_a, targets_b
        self.q0 = as_array(q0, "q0", ndim=1)
        self.dt = float(dt)
        self.profile = profile
        self._la = L - 2

    def rollout(self, theta: np.ndarray) -> dict[str, np.ndarray]:
        """Roll out the profile: ``alpha`` (T,), errors ``e_a``, ``e_b`` (T,) (norms after each
        step, task units), configurations ``q`` (T + 1, nq)."""
        alpha = self.profile(theta)
        state = RobotState(self.ik.robot)
        q = self.q0.copy()
        qs, ea, eb = [q.copy()], np.empty(self.T), np.empty(self.T)
        for t in range(self.T):  # the IK is a recursion over time
            if self.targets_a is not None:
                self.task_a.set_target(self.targets_a[t])
            if self.targets_b is not None:
                self.task_b.set_target(self.targets_b[t])
            self.ik.set_priority(self._la, self._la + 1, float(alpha[t]))
            q, _ = self.ik.step(q, self.dt)
            state.update(q)
            ea[t] = np.linalg.norm(self.task_a.compute_error(state))
            eb[t] = np.linalg.norm(self.task_b.compute_error(state))
            qs.append(q.copy())
        return {"alpha": alpha, "e_a": ea, "e_b": eb, "q": np.array(qs)}

    def cost_of(self, e_a: np.ndarray, e_b: np.ndarray) -> float:
        """J from the error norms (T,) of a rollout."""
        return float(self.wa @ e_a**2 + self.wb @ e_b**2)

    def __call__(self, theta: np.ndarray) -> float:
        r = self.rollout(theta)
        return self.cost_of(r["e_a"], r["e_b"])
