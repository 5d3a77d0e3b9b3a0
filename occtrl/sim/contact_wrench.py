"""Ground contact wrenches read back from MuJoCo, one per sole."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

_EDGES = np.arange(4)  # a dimension-3 pyramidal contact has 4 edge forces in efc_force
_NEXT, _PREV = np.array([1, 2, 0]), np.array([2, 0, 1])  # (r × f)_i = r_{i+1} f_{i+2} - r_{i+2} f_{i+1}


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
    n = len(origins)
    if d.ncon == 0:
        return np.zeros((n, 6))
    con = d.contact  # each attribute read of the binding builds a view: read each once
    geom = con.geom
    g1, g2 = geom[:, 0], geom[:, 1]
    sole = pairs[0][g1, g2]
    if sole.min() >= 0:  # every contact is a sole's (standing): views, no gathers
        idx, sign = slice(None), pairs[1][g1, g2]
    else:
        idx = np.flatnonzero(sole >= 0)
        if idx.size == 0:
            return np.zeros((n, 6))
        sole, sign = sole[idx], pairs[1][g1[idx], g2[idx]]
    local = _contact_forces(m, d, con, idx)
    k = local.shape[0]
    frame = con.frame[idx].reshape(k, 3, 3)
    f = (local[:, None, :3] @ frame)[:, 0]  # frameᵀ f_local, row by row
    f *= sign[:, None]
    r = con.pos[idx] - origins[sole]
    wrench = np.empty((k, 6))
    wrench[:, :3] = f
    np.subtract(r[:, _NEXT] * f[:, _PREV], r[:, _PREV] * f[:, _NEXT], out=wrench[:, 3:])  # r × f (np.cross costs ~10 µs a call)
    if local.shape[1] > 3:
        wrench[:, 3:] += sign[:, None] * (local[:, None, 3:] @ frame)[:, 0]
    out = np.zeros((n, 6))
    np.add.at(out, sole, wrench)  # sum per sole
    return out


def _contact_forces(m: mujoco.MjModel, d: mujoco.MjData, con: Any, idx: np.ndarray | slice) -> np.ndarray:
    """Contact-frame forces of contacts ``idx`` of ``con`` (``d.contact``, read once by the
    caller): (k, 3) for pyramidal cones of dimension 3, decoded from ``efc_force`` as ``mj_contactForce`` does (normal = sum of the four edge
    forces, tangent j = (edge 2j - edge 2j+1) μ_j), else (k, 6) from ``mj_contactForce``."""
    if m.opt.cone == 0 and (con.dim[idx] == 3).all():  # mjCONE_PYRAMIDAL
        edges = d.efc_force[con.efc_address[idx][:, None] + _EDGES]
        mu = con.friction[idx]
        out = np.empty((edges.shape[0], 3))
        edges.sum(axis=1, out=out[:, 0])
        diff = edges[:, 0::2] - edges[:, 1::2]  # (edge 0 - edge 1, edge 2 - edge 3)
        np.multiply(diff, mu[:, :2], out=out[:, 1:])
        return out
    idx = np.arange(d.ncon)[idx]
    local = np.empty((idx.size, 6))
    for r, i in enumerate(idx):
        mujoco.mj_contactForce(m, d, int(i), local[r])
    return local
