"""Ground contact wrenches read back from MuJoCo, one per sole."""

from __future__ import annotations

import mujoco
import numpy as np

_EDGES = np.arange(4)  # a dimension-3 pyramidal contact has 4 edge forces in efc_force


def ground_pairs(ngeom: int, ground: int, sole_of_geom: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lookup tables over geom pairs ``(geom1, geom2)`` of a contact with the ground.

    Args:
        ngeom: number of geoms of the model.
        ground: the ground's geom id.
        sole_of_geom: (ngeom,) sole index of each geom, -1 for geoms of no sole.

    Returns:
        sole (ngeom, ngeom): the sole index of a (ground, sole geom) pair, -1 otherwise;
        sign (ngeom, ngeom): +1 where the sole geom is ``geom2`` (MuJoCo's contact force
        acts on ``geom2``), -1 where it is ``geom1``.
    """
    sole = np.full((ngeom, ngeom), -1, dtype=int)
    sign = np.zeros((ngeom, ngeom))
    sole[ground, :], sole[:, ground] = sole_of_geom, sole_of_geom
    sole[ground, ground] = -1
    sign[ground, :], sign[:, ground] = 1.0, -1.0
    return sole, sign


def sole_wrenches(m: mujoco.MjModel, d: mujoco.MjData, pairs: tuple[np.ndarray, np.ndarray], origins: np.ndarray) -> np.ndarray:
    """Wrench the ground exerts on each sole, from the contacts of the last step.

    MuJoCo's contact frame has the normal as its first row, pointing from ``geom1`` to
    ``geom2``; ``mj_contactForce`` gives the force on ``geom2`` in that frame (normal,
    tangent 1, tangent 2, then torsional and rolling torques when ``condim`` > 3), applied
    at the contact point.

    Args:
        m, d: MuJoCo model and data.
        pairs: the tables of :func:`ground_pairs`.
        origins: sole frame origins (n_soles, 3) in the world, metres.

    Returns:
        (n_soles, 6): force (N) then torque about the sole frame's origin (N·m), world frame.
    """
    out = np.zeros((len(origins), 6))
    if d.ncon == 0:
        return out
    geom = d.contact.geom
    sole = pairs[0][geom[:, 0], geom[:, 1]]
    idx = np.flatnonzero(sole >= 0)
    if idx.size == 0:
        return out
    sole, sign = sole[idx], pairs[1][geom[idx, 0], geom[idx, 1]]
    local = _contact_forces(m, d, idx)
    frame = d.contact.frame[idx].reshape(-1, 3, 3)
    wrench = np.empty((idx.size, 6))
    f = wrench[:, :3] = sign[:, None] * np.einsum("kji,kj->ki", frame, local[:, :3])  # frameᵀ f_local
    r = d.contact.pos[idx] - origins[sole]
    t = wrench[:, 3:]
    t[:, 0] = r[:, 1] * f[:, 2] - r[:, 2] * f[:, 1]  # r × f, by columns (np.cross costs ~10 µs a call)
    t[:, 1] = r[:, 2] * f[:, 0] - r[:, 0] * f[:, 2]
    t[:, 2] = r[:, 0] * f[:, 1] - r[:, 1] * f[:, 0]
    if local.shape[1] > 3:
        t += sign[:, None] * np.einsum("kji,kj->ki", frame, local[:, 3:])
    return (sole == np.arange(len(origins))[:, None]) @ wrench  # sum per sole


def _contact_forces(m: mujoco.MjModel, d: mujoco.MjData, idx: np.ndarray) -> np.ndarray:
    """Contact-frame forces of contacts ``idx``: (k, 3) for pyramidal cones of dimension 3,
    decoded from ``efc_force`` as ``mj_contactForce`` does (normal = sum of the four edge
    forces, tangent j = (edge 2j - edge 2j+1) μ_j), else (k, 6) from ``mj_contactForce``."""
    if m.opt.cone == 0 and (d.contact.dim[idx] == 3).all():  # mjCONE_PYRAMIDAL
        edges = d.efc_force[d.contact.efc_address[idx][:, None] + _EDGES]
        mu = d.contact.friction[idx]
        out = np.empty((idx.size, 3))
        out[:, 0] = edges.sum(axis=1)
        out[:, 1] = (edges[:, 0] - edges[:, 1]) * mu[:, 0]
        out[:, 2] = (edges[:, 2] - edges[:, 3]) * mu[:, 1]
        return out
    local = np.empty((idx.size, 6))
    for r, i in enumerate(idx):
        mujoco.mj_contactForce(m, d, int(i), local[r])
    return local
