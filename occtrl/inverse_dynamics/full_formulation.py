"""Inverse dynamics on (v̇, f, τ): every equation of motion kept as an equality."""

from __future__ import annotations

import numpy as np

from ..qp.hard_constraints import HardConstraints
from .formulation import Formulation
from .reduced_formulation import EPSILON
from .step_data import StepData


class FullFormulation(Formulation):
    """Variables ``x = (v̇, f, τ)`` (nv + nf + na).

    Hard equalities: the floating-base dynamics ``M v̇ - J_cᵀ f - Sᵀ τ = -h`` (nv rows) and
    the rigid contacts ``J_c v̇ = a_c``; two-sided rows: the wrench cones; bounds: the joint
    limits on v̇ and the torque limits on τ.
    """

    name = "full"

    def _size(self) -> int:
        return self.nv + self.nf + self.na

    def _allocate_hard(self) -> HardConstraints:
        nv, nf, na, mc = self.nv, self.nf, self.na, self.cone.shape[0]
        me = nv + nf
        A = np.zeros((me, self.n))
        A[6:nv, nv + nf :] = -np.eye(na)
        C = np.zeros((mc, self.n))
        C[:, nv : nv + nf] = self.cone
        self._groups = {"torque_limits": (np.zeros(0, int), nv + nf + np.arange(na)), "joint_limits": (np.zeros(0, int), self.limited)}
        self._metric_diag = np.r_[np.ones(nv), np.zeros(nf), np.full(na, EPSILON)]
        return HardConstraints(self.n, A=A, b=np.zeros(me), C=C, l=self.cone_l.copy(), u=self.cone_u.copy(),
                               lb=np.full(self.n, -np.inf), ub=np.full(self.n, np.inf))  # fmt: skip

    def assemble(self, d: StepData) -> None:
        nv, nf = self.nv, self.nf
        hard = self.hard
        A, b = hard.A, hard.b
        A[:nv, :nv] = d.M
        A[:nv, nv : nv + nf] = -d.Jc.T
        b[:nv] = -d.h
        A[nv:, :nv] = d.Jc
        b[nv:] = d.ac
        hard.lb[:nv], hard.ub[:nv] = d.lo, d.hi
        hard.lb[nv + nf :], hard.ub[nv + nf :] = -d.tau_max, d.tau_max
        for lv, Ak, bk in zip(self.levels, d.task_A, d.task_b):
            lv.A[:, :nv] = Ak
            lv.b[:] = bk
        self.metric[nv : nv + nf, nv : nv + nf] = self.internal_wrench_metric(d) + EPSILON * np.eye(nf)
        self.stamp_levels()

    def recover(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        nv, nf = self.nv, self.nf
        return x[:nv], x[nv : nv + nf], x[nv + nf :]
