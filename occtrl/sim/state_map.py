"""The one mapping between MuJoCo's and Pinocchio's coordinates of a floating-base robot.

============  ======================================  ======================================
              MuJoCo (``qpos``, ``qvel``)              Pinocchio (``q``, ``v``)
============  ======================================  ======================================
joint order   order of the bodies in its tree         order of the joints in ``model.names``
base q        ``[p (3), w, x, y, z]``                 ``[p (3), x, y, z, w]``
base v        ``[ṗ in world (3), ω in base (3)]``     ``[Rᵀṗ in base (3), ω in base (3)]``
============  ======================================  ======================================

With ``R`` the base rotation and ``P`` the joint permutation, ``v = T qvel`` with
``T = diag(Rᵀ, I₃, P)``. Power is the same in both (``τ·v = qfrc·qvel``), so generalized
forces map by ``T⁻ᵀ = diag(Rᵀ, I₃, P)`` too: the same matrix. The mass matrices are
``M = T⁻ᵀ M_mj T⁻¹``. Accelerations pick up the derivative of ``Rᵀ``:
``v̇ = T qacc + Ṫ qvel`` with ``Ṫ qvel = [-ω × (Rᵀṗ), 0, 0]``; this is why MuJoCo's bias
force equals Pinocchio's ``rnea(q, v, Ṫ qvel)`` mapped back, not ``rnea(q, v, 0)``.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..exceptions import InputError


class StateMap:
    """Maps configurations, velocities, accelerations, forces and mass matrices between a
    MuJoCo model and the Pinocchio model of the same robot (matched by joint name).

    Args:
        mj_model: MuJoCo model with one free joint (the base) and the robot's 1-dof joints.
        pin_model: Pinocchio model with a free-flyer root and 1-dof joints.

    Attributes:
        nq, nv: Pinocchio sizes (equal to MuJoCo's).
        qpos_index: ``qpos[qpos_index] = q[7:]`` (na,).
        dof_index: ``qvel[dof_index] = v[6:]`` (na,).
        base_qpos, base_dof: addresses of the free joint in ``qpos`` and ``qvel``.
    """

    def __init__(self, mj_model: mujoco.MjModel, pin_model) -> None:
        free = [j for j in range(mj_model.njnt) if mj_model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
        if len(free) != 1:
            raise InputError(f"the MuJoCo model has {len(free)} free joints; the map needs exactly one (the base)")
        if pin_model.njoints < 2 or pin_model.joints[1].shortname() != "JointModelFreeFlyer":
            raise InputError("the Pinocchio model has no free-flyer root joint")
        if (mj_model.nq, mj_model.nv) != (pin_model.nq, pin_model.nv):
            raise InputError(f"sizes differ: MuJoCo nq/nv {mj_model.nq}/{mj_model.nv}, Pinocchio {pin_model.nq}/{pin_model.nv}")
        self.nq, self.nv = pin_model.nq, pin_model.nv
        self.base_qpos = int(mj_model.jnt_qposadr[free[0]])
        self.base_dof = int(mj_model.jnt_dofadr[free[0]])
        qpos, dof = [], []
        for j in range(2, pin_model.njoints):
            name, joint = pin_model.names[j], pin_model.joints[j]
            if joint.nq != 1 or joint.nv != 1:
                raise InputError(f"joint {name!r}: {joint.shortname()} is not a 1-dof joint; the map handles revolute and prismatic joints")
            jid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if jid < 0:
                raise InputError(f"joint {name!r} of the Pinocchio model is not in the MuJoCo model")
            qpos.append(mj_model.jnt_qposadr[jid])
            dof.append(mj_model.jnt_dofadr[jid])
        self.qpos_index = np.array(qpos, dtype=int)
        self.dof_index = np.array(dof, dtype=int)
        self._bq = slice(self.base_qpos, self.base_qpos + 7)
        self._bv = slice(self.base_dof, self.base_dof + 6)
        self._qperm = np.concatenate([np.arange(self.base_qpos, self.base_qpos + 7)[[0, 1, 2, 4, 5, 6, 3]], self.qpos_index])
        self._vperm = np.concatenate([np.arange(self.base_dof, self.base_dof + 6), self.dof_index])

    # ------------------------------------------------------------------ configurations
    def q_from_mujoco(self, qpos: np.ndarray) -> np.ndarray:
        """Pinocchio ``q`` (nq,) from MuJoCo ``qpos`` (nq,)."""
        return np.asarray(qpos, dtype=float)[self._qperm]

    def q_to_mujoco(self, q: np.ndarray) -> np.ndarray:
        """MuJoCo ``qpos`` (nq,) from Pinocchio ``q`` (nq,)."""
        out = np.empty(self.nq)
        out[self._qperm] = q
        return out

    def base_rotation(self, qpos: np.ndarray) -> np.ndarray:
        """World rotation of the base (3, 3) from MuJoCo ``qpos`` (quaternion normalized)."""
        quat = np.array(qpos[self.base_qpos + 3 : self.base_qpos + 7], dtype=float)
        mujoco.mju_normalize4(quat)
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, quat)
        return R.reshape(3, 3)

    # ------------------------------------------------------------------ velocities, forces
    def v_from_mujoco(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """Pinocchio ``v`` (nv,) from MuJoCo ``qvel`` (nv,) at ``qpos``: ``T qvel``."""
        v = np.asarray(qvel, dtype=float)[self._vperm]
        v[:3] = self.base_rotation(qpos).T @ v[:3]
        return v

    def v_to_mujoco(self, qpos: np.ndarray, v: np.ndarray) -> np.ndarray:
        """MuJoCo ``qvel`` (nv,) from Pinocchio ``v`` (nv,) at ``qpos``: ``T⁻¹ v``."""
        v = np.array(v, dtype=float)
        v[:3] = self.base_rotation(qpos) @ v[:3]
        out = np.empty(self.nv)
        out[self._vperm] = v
        return out

    def force_from_mujoco(self, qpos: np.ndarray, qfrc: np.ndarray) -> np.ndarray:
        """Pinocchio generalized force (nv,) from a MuJoCo one (``qfrc_*``): ``T⁻ᵀ qfrc``."""
        return self.v_from_mujoco(qpos, qfrc)  # T⁻ᵀ = T: R is orthogonal

    def force_to_mujoco(self, qpos: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """MuJoCo generalized force (nv,) from a Pinocchio one: ``Tᵀ tau``."""
        return self.v_to_mujoco(qpos, tau)

    def a_from_mujoco(self, qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray) -> np.ndarray:
        """Pinocchio ``v̇`` (nv,) from MuJoCo ``qacc``: ``T qacc + Ṫ qvel``."""
        a = self.v_from_mujoco(qpos, qacc)
        a[:3] += self.velocity_derivative_term(qpos, qvel)
        return a

    def velocity_derivative_term(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """Linear part of ``Ṫ qvel`` (3,): ``-ω × (Rᵀṗ)``, m/s²."""
        v = self.v_from_mujoco(qpos, qvel)
        return -np.cross(v[3:6], v[:3])

    def mass_matrix_from_mujoco(self, qpos: np.ndarray, M_mj: np.ndarray) -> np.ndarray:
        """Pinocchio's mass matrix (nv, nv) from MuJoCo's dense one: ``T⁻ᵀ M_mj T⁻¹``."""
        Tinv_T = np.asarray(M_mj, dtype=float)[np.ix_(self._vperm, self._vperm)]
        R = self.base_rotation(qpos)
        Tinv_T[:3, :] = R.T @ Tinv_T[:3, :]
        Tinv_T[:, :3] = Tinv_T[:, :3] @ R
        return Tinv_T
