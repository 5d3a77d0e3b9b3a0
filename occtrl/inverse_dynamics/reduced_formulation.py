"""Inverse dynamics on (v̇, f): the torques eliminated through the actuated rows."""

from __future__ import annotations

import numpy as np

from ..qp.hard_constraints import HardConstraints
from .formulation import Formulation
from .step_data import StepData

#: weight of the wrench and torque directions the damping leaves free (a positive definite
#: Hessian for the dual active set), relative to ``||v̇||²``
EPSILON = 1e-8


class ReducedFormulation(Formulation):
    """Variables ``x = (v̇, f)`` (nv + nf); ``τ = M_a v̇ + h_a - J_caᵀ f``.

    Hard equalities: the base rows of the dynamics ``M_b v̇ - J_cbᵀ f = -h_b`` and the rigid
    contacts ``J_c v̇ = a_c``; two-sided rows: the wrench cones and the torque limits on
    ``[M_a, -J_caᵀ] x``; bounds: the joint limits on v̇. The QPs keep these equalities
    (DAQP eliminates them inside).
    """

    name = "reduced"

    def _size(self) -> int:
        return self.nv + self.nf

    def _allocate_hard(self) -> HardConstraints:
        nv, nf, na, mc = self.nv, self.nf, self.na, self.cone.shape[0]
        me = 6 + nf
        A, C = np.zeros((me, self.n)), np.zeros((mc + na, self.n))
        l, u = np.full(mc + na, -np.inf), np.full(mc + na, np.inf)
        C[:mc, nv:] = self.cone
        l[:mc], u[:mc] = self.cone_l, self.cone_u
        self._groups = {"torque_limits": (np.arange(mc, mc + na), np.zeros(0, int)), "joint_limits": (np.zeros(0, int), self.limited)}
        return HardConstraints(self.n, A=A, b=np.zeros(me), C=C, l=l, u=u, lb=np.full(self.n, -np.inf), ub=np.full(self.n, np.inf))

    def assemble(self, d: StepData) -> None:
        nv, nf, mc = self.nv, self.nf, self.cone.shape[0]
        hard = self.hard
        A, b = hard.A, hard.b
        A[:6, :nv] = d.M[:6]
        b[:6] = -d.h[:6]
        if nf:
            A[:6, nv:] = -d.Jc[:, :6].T
            A[6:, :nv] = d.Jc
            b[6:] = d.ac
        hard.C[mc:, :nv] = d.M[6:]
        hard.C[mc:, nv:] = -d.Jc[:, 6:].T
        np.subtract(-d.tau_max, d.h[6:], out=hard.l[mc:])
        np.subtract(d.tau_max, d.h[6:], out=hard.u[mc:])
        hard.lb[:nv], hard.ub[:nv] = d.lo, d.hi
        for lv, Ak, bk in zip(self.levels, d.task_A, d.task_b):
            lv.A[:, :nv] = Ak
            lv.b[:] = bk
        self.metric[nv:, nv:] = self.internal_wrench_metric(d) + EPSILON * np.eye(nf)
        self.stamp_levels()
        self._M_a, self._h_a, self._JcaT = d.M[6:], d.h[6:], d.Jc[:, 6:].T

    def recover(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        dv, f = x[: self.nv], x[self.nv :]
        return dv, f, self._M_a @ dv + self._h_a - self._JcaT @ f
