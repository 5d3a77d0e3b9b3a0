"""Inverse dynamics on the nullspace of its equalities: no equality left in the QPs."""

from __future__ import annotations

import numpy as np

from ..qp.hard_constraints import HardConstraints
from ._linalg import complete_qr, solve_upper_transposed, triangular_rank_ok
from .formulation import Formulation, SingularContactError
from .step_data import StepData


class NullspaceFormulation(Formulation):
    """The equalities eliminated by a nullspace basis, in two structured stages.

    1. Rigid contacts ``J_c v̇ = a_c`` (without contacts: the base rows of the dynamics,
       ``M_b v̇ = -h_b``): with ``J_cᵀ = Q R`` (complete QR),
       ``v̇ = v̇_p + N u``, ``v̇_p = Q_1 R⁻ᵀ a_c`` (least norm), ``N = Q_2`` orthonormal.
    2. Base rows of the dynamics ``J_cbᵀ f = M_b v̇ + h_b`` solved for the wrenches
       (:meth:`~Formulation.wrench_split`): ``f = f_0 + F_u u + F_y y``, ``y`` the internal
       wrenches (nf - 6 of them with two feet down, none with one).
    3. The actuated rows give the torques: ``τ = M_a v̇ + h_a - J_caᵀ f = τ_0 + T z``.

    Variables ``z = (u, y)``: nv - nf + nf - 6 = nv - 6 of them with contacts (32 on Talos,
    whatever the number of feet down). Every hard constraint becomes a two-sided row on z
    (cones, torque limits, joint limits; scaled to unit norm) and no equality is left. The particular solution
    is the damping metric's least-norm one and the basis is orthonormal in it, so the
    damping of the physical variables is exactly ``||u||² + wrench_ratio ||y||²``.
    """

    name = "nullspace"

    def _size(self) -> int:
        self.m_contact = self.nf if self.nf else 6
        self.nu = self.nv - self.m_contact
        self.ny = max(self.nf - 6, 0)
        return self.nu + self.ny

    def _allocate_hard(self) -> HardConstraints:
        mc, na, mj = self.cone.shape[0], self.na, self.limited.size
        self._rows = (slice(0, mc), slice(mc, mc + na), slice(mc + na, mc + na + mj))
        C = np.zeros((mc + na + mj, self.n))
        l, u = np.full(C.shape[0], -np.inf), np.full(C.shape[0], np.inf)
        hard = HardConstraints(self.n, C=C, l=l, u=u)
        self.T = np.zeros((na, self.n))  # τ = τ_0 + T z
        self.Zf = np.zeros((self.nf, self.n))  # f = f_0 + Z_f z
        self._metric_diag = np.r_[np.ones(self.nu), np.full(self.ny, self.wrench_ratio)]
        _, rt, rj = self._rows
        self._groups = {"joint_limits": (np.arange(rj.start, rj.stop), np.zeros(0, int)),
                        "torque_limits": (np.arange(rt.start, rt.stop), np.zeros(0, int))}  # fmt: skip
        return hard

    def assemble(self, d: StepData) -> None:
        nu, nf = self.nu, self.nf
        if nf:
            JA, bA = d.Jc, d.ac
        else:
            JA, bA = d.M[:6], -d.h[:6]
        Q, R = complete_qr(JA.T)
        if not triangular_rank_ok(R):
            raise SingularContactError("the contact rows are rank deficient (a singular leg?)")
        m = self.m_contact
        self.vp = vp = Q[:, :m] @ solve_upper_transposed(R, bA)
        self.N = N = Q[:, m:]
        Ma = d.M[6:]
        T, Zf = self.T, self.Zf
        T[:, :nu] = Ma @ N
        T[:, nu:] = 0.0
        self.tau0 = Ma @ vp + d.h[6:]
        if nf:
            rhs = np.empty((6, 1 + nu))
            Mb = d.M[:6]
            rhs[:, 0] = Mb @ vp + d.h[:6]
            rhs[:, 1:] = Mb @ N
            X, Fy = self.wrench_split(d, rhs)
            self.f0 = X[:, 0]
            Zf[:, :nu] = X[:, 1:]
            Zf[:, nu:] = Fy
            JcaT = d.Jc[:, 6:].T
            T -= JcaT @ Zf
            self.tau0 -= JcaT @ self.f0
        else:
            self.f0 = np.zeros(0)
        self._fill_rows(d)
        self.stamp_levels()

    def _fill_rows(self, d: StepData) -> None:
        nu = self.nu
        vp, N = self.vp, self.N
        for lv, A, b in zip(self.levels, d.task_A, d.task_b):
            np.matmul(A, N, out=lv.A[:, :nu])
            np.subtract(b, A @ vp, out=lv.b)
        hard, (rc, rt, rj) = self.hard, self._rows
        C, l, u = hard.C, hard.l, hard.u
        if self.nf:
            np.matmul(self.cone, self.Zf, out=C[rc])
            cf = self.cone @ self.f0
            np.subtract(self.cone_l, cf, out=l[rc])
            np.subtract(self.cone_u, cf, out=u[rc])
        C[rt] = self.T
        np.subtract(-d.tau_max, self.tau0, out=l[rt])
        np.subtract(d.tau_max, self.tau0, out=u[rt])
        lim = self.limited
        C[rj, :nu] = N[lim]
        np.subtract(d.lo[lim], vp[lim], out=l[rj])
        np.subtract(d.hi[lim], vp[lim], out=u[rj])
        # unit rows: cone rows in N, torque rows in N m with inertia-sized coefficients, joint
        # rows in rad/s² differ by orders of magnitude, which the dual active set pays for
        # (measured: level-0 QPs declared infeasible on pushed Talos states)
        s = np.sqrt(np.einsum("ij,ij->i", C, C))
        s[s < 1e-12] = 1.0
        np.reciprocal(s, out=s)
        C *= s[:, None]
        l *= s
        u *= s

    def recover(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.vp + self.N @ x[: self.nu], self.f0 + self.Zf @ x, self.tau0 + self.T @ x
