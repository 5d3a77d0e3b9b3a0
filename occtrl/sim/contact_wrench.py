"""Ground contact wrenches read back from MuJoCo, one per sole."""

from __future__ import annotations

import mujoco
import numpy as np

#: Levi-Civita symbol: ``(a × b)_i = ε_ijk a_j b_k``, one einsum for k rows (np.cross costs ~10 µs a call).
_EPS = np.zeros((3, 3, 3))
_EPS[0, 1, 2] = _EPS[1, 2, 0] = _EPS[2, 0, 1] = 1.0
_EPS[0, 2, 1] = _EPS[2, 1, 0] = _EPS[1, 0, 2] = -1.0


def ground_contacts(d: mujoco.MjData, ground: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Contacts of the last step that involve the ground.

    Returns:
        contact indices (k,), the other geom of each (k,), and the sign (k,) that turns
        MuJoCo's contact force (on ``geom2``) into the force on that other geom.
    """
    geom = d.contact.geom  # (ncon, 2)
    on1, on2 = geom[:, 0] == ground, geom[:, 1] == ground
    idx = np.flatnonzero(on1 | on2)
    return idx, np.where(on1[idx], geom[idx, 1], geom[idx, 0]), np.where(on1[idx], 1.0, -1.0)


def sole_wrenches(m: mujoco.MjModel, d: mujoco.MjData, sole_of_geom: np.ndarray, origins: np.ndarray, ground: int) -> np.ndarray:
    """Wrench the ground exerts on each sole, from the contacts of the last step.

    MuJoCo's contact frame has the normal as its first row, pointing from ``geom1`` to
    ``geom2``; ``mj_contactForce`` gives the force on ``geom2`` in that frame (normal,
    tangent 1, tangent 2, then torsional and rolling torques when ``condim`` > 3), applied
    at the contact point.

    Args:
        m, d: MuJoCo model and data.
        sole_of_geom: (ngeom,) sole index of each geom, -1 for geoms of no sole.
        origins: sole frame origins (n_soles, 3) in the world, metres.
        ground: the ground's geom id.

    Returns:
        (n_soles, 6): force (N) then torque about the sole frame's origin (N·m), world frame.
    """
    out = np.zeros((len(origins), 6))
    idx, other, sign = ground_contacts(d, ground)
    sole = sole_of_geom[other]
    keep = sole >= 0
    idx, sole, sign = idx[keep], sole[keep], sign[keep]
    if idx.size == 0:
        return out
    local = _contact_forces(m, d, idx)
    frame = d.contact.frame[idx].reshape(-1, 3, 3)
    f = sign[:, None] * np.einsum("kji,kj->ki", frame, local[:, :3])  # frameᵀ f_local
    t = np.einsum("ijk,nj,nk->ni", _EPS, d.contact.pos[idx] - origins[sole], f)
    if local.shape[1] > 3:
        t += sign[:, None] * np.einsum("kji,kj->ki", frame, local[:, 3:])
    for s in range(len(origins)):
        rows = sole == s
        out[s, :3], out[s, 3:] = f[rows].sum(axis=0), t[rows].sum(axis=0)
    return out


def _contact_forces(m: mujoco.MjModel, d: mujoco.MjData, idx: np.ndarray) -> np.ndarray:
    """Contact-frame forces of contacts ``idx``: (k, 3) for pyramidal cones of dimension 3,
    decoded from ``efc_force`` as ``mj_contactForce`` does (normal = sum of the four edge
    forces, tangent j = (edge 2j - edge 2j+1) μ_j), else (k, 6) from ``mj_contactForce``."""
    dim = d.contact.dim[idx]
    if m.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL and (dim == 3).all():
        edges = d.efc_force[d.contact.efc_address[idx][:, None] + np.arange(4)]
        mu = d.contact.friction[idx, :2]
        return np.stack([edges.sum(axis=1), (edges[:, 0] - edges[:, 1]) * mu[:, 0], (edges[:, 2] - edges[:, 3]) * mu[:, 1]], axis=1)
    local = np.empty((idx.size, 6))
    for r, i in enumerate(idx):
        mujoco.mj_contactForce(m, d, int(i), local[r])
    return local
