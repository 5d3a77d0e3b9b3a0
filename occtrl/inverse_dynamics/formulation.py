"""Abstract base of the inverse-dynamics formulations: the hierarchy's variables, levels and
hard rows for one set of active contacts."""

from __future__ import annotations

import abc
from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from ..qp.hard_constraints import HardConstraints
from ..qp.level_rows import LevelRows, new_version
from ._linalg import complete_qr, solve_upper_transposed, triangular_rank_ok
from .step_data import StepData


class SingularContactError(np.linalg.LinAlgError):
    """The contact (or base-dynamics) rows are rank deficient at this configuration."""


class Formulation(abc.ABC):
    """The strict hierarchy of one step, built from :class:`StepData`.

    Every formulation solves the same lexicographic problem: the levels' rows on v̇, under
    the floating-base dynamics, the rigid contacts, the contact wrench cones, the torque
    limits and the joint limits in acceleration form (hard at every level), regularized by
    ``damping * (||v̇||² + wrench_ratio ||P f̃||²)`` with ``f̃ = D f`` the scaled wrenches
    (``D`` = 1 on forces, 1 / ``torque_length`` on torques) and ``P`` the orthogonal
    projector on the internal wrenches (those with no net effect on the base: the
    indeterminate split of the load between two feet); the net wrench is not damped, so the
    regularization never biases the accelerations through it. They differ in variables:
    ``"nullspace"`` (the equalities eliminated), ``"reduced"`` (v̇, f) and ``"full"`` (v̇, f, τ).

    Args:
        nv: velocity dimension.
        cone: (mc, nf) stacked contact wrench cone rows of the active contacts.
        cone_l, cone_u: (mc,) their bounds.
        level_dims: rows of each level.
        limited: indices of the v̇ coordinates with a finite joint limit.
        torque_length: the length (m) that scales torques against forces in the damping.
        wrench_ratio: weight of the internal wrenches (scaled, N²) against ``||v̇||²``.

    Attributes:
        n: number of variables. levels: per level, its rows on the variables (filled by
        :meth:`assemble`). hard: the hard constraints. metric: (n, n) the damping's metric.
        groups: hard rows and bounds by name (``"torque_limits"``, ``"joint_limits"``):
        (row indices of ``hard.C``, variable indices of bounds), relaxed in that order
        when the hard constraints cannot all hold.
    """

    name: ClassVar[str] = "abstract"

    def __init__(self, nv: int, cone: np.ndarray, cone_l: np.ndarray, cone_u: np.ndarray, level_dims: Sequence[int],
                 limited: np.ndarray, torque_length: float, wrench_ratio: float) -> None:  # fmt: skip
        self.nv, self.na, self.nf = nv, nv - 6, cone.shape[1]
        self.cone, self.cone_l, self.cone_u = cone, cone_l, cone_u
        self.limited = np.asarray(limited, dtype=int)
        nc = self.nf // 6
        self.Dinv = np.tile(np.r_[np.ones(3), np.full(3, torque_length)], nc)  # f = D⁻¹ f̃
        self.wrench_ratio = float(wrench_ratio)
        self.n = self._size()
        self.levels = [LevelRows.empty(self.n, m) for m in level_dims]
        self._metric_diag = np.ones(self.n)
        self._groups: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self.hard = self._allocate_hard()
        self.metric = np.diag(self._metric_diag)
        self.groups = self._groups

    # ------------------------------------------------------------------ interface
    @abc.abstractmethod
    def _size(self) -> int:
        """Number of variables."""

    @abc.abstractmethod
    def _allocate_hard(self) -> HardConstraints:
        """Buffers of the hard constraints."""

    @abc.abstractmethod
    def assemble(self, d: StepData) -> None:
        """Fill ``levels``, ``hard`` and ``metric`` for this step.

        Raises:
            SingularContactError: rank-deficient contact rows.
        """

    @abc.abstractmethod
    def recover(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(v̇ (nv,), f (nf,), τ (na,)) of a solution ``x`` (n,)."""

    # ------------------------------------------------------------------ shared pieces
    def wrench_split(self, d: StepData, rhs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The contact wrenches that give a net base wrench, and the internal ones.

        The base rows of the dynamics read ``J_cbᵀ f = w`` (``J_cb`` the base columns of
        ``J_c``, invertible per contact). With ``Bᵀ = D⁻¹ J_cb = Q R`` (complete QR),
        ``f = D⁻¹ Q_1 R⁻ᵀ w + D⁻¹ Q_2 y``: the first term the least-scaled-norm wrenches
        for ``w``, ``Q_2`` (nf, nf - 6) the orthonormal internal wrenches.

        Args:
            d: the step.
            rhs: (6, p) net base wrenches w.

        Returns:
            (nf, p) the particular wrenches of each column of ``rhs``, and ``D⁻¹ Q_2``.
        """
        Q, R = complete_qr(self.Dinv[:, None] * d.Jc[:, :6])
        if not triangular_rank_ok(R):
            raise SingularContactError("the contacts' base Jacobians are rank deficient")
        Dinv = self.Dinv[:, None]
        return Dinv * (Q[:, :6] @ solve_upper_transposed(R, rhs)), Dinv * Q[:, 6:]

    def internal_wrench_metric(self, d: StepData) -> np.ndarray:
        """``wrench_ratio D Q_2 Q_2ᵀ D`` (nf, nf): the damping's metric on f (class docstring)."""
        if self.nf <= 6:
            return np.zeros((self.nf, self.nf))
        _, Fy = self.wrench_split(d, np.zeros((6, 1)))
        D = 1.0 / self.Dinv
        Q2 = D[:, None] * Fy
        return self.wrench_ratio * (D[:, None] * (Q2 @ Q2.T)) * D[None, :]

    def stamp_levels(self) -> None:
        """New version stamps on the levels' rows (called by every :meth:`assemble`): the
        hierarchy solver then recomputes each level's Hessian, which depends on the rows and
        on a metric that may change in place, without comparing the rows themselves."""
        for lv in self.levels:
            lv.A_version = new_version()

    def softened(self, names: Sequence[str]) -> tuple[HardConstraints, LevelRows]:
        """The hard constraints without the groups ``names``, and those groups as
        inequality rows ``G x <= h`` of a level (to be put above the others)."""
        hard = self.hard
        rows = np.concatenate([self.groups[k][0] for k in names]).astype(int)
        bounds = np.concatenate([self.groups[k][1] for k in names]).astype(int)
        keep = np.setdiff1d(np.arange(hard.n_in), rows)
        lb, ub = hard.lb.copy(), hard.ub.copy()
        lb[bounds], ub[bounds] = -np.inf, np.inf
        kept = HardConstraints(hard.n, A=hard.A, b=hard.b, C=hard.C[keep], l=hard.l[keep], u=hard.u[keep], lb=lb, ub=ub)
        G, h = [], []
        for i in rows:
            if np.isfinite(hard.u[i]):
                G.append(hard.C[i])
                h.append(hard.u[i])
            if np.isfinite(hard.l[i]):
                G.append(-hard.C[i])
                h.append(-hard.l[i])
        eye = np.eye(hard.n)
        for j in bounds:
            if np.isfinite(hard.ub[j]):
                G.append(eye[j])
                h.append(hard.ub[j])
            if np.isfinite(hard.lb[j]):
                G.append(-eye[j])
                h.append(-hard.lb[j])
        n = hard.n
        return kept, LevelRows(np.zeros((0, n)), np.zeros(0), np.array(G).reshape(-1, n), np.array(h, dtype=float))
