"""Ground contact wrenches read back from MuJoCo, one per sole."""

from __future__ import annotations

import mujoco
import numpy as np


def sole_wrenches(m: mujoco.MjModel, d: mujoco.MjData, sole_of_geom: dict[int, int], origins: np.ndarray, ground: int) -> np.ndarray:
    """Wrench the ground exerts on each sole, from the contacts of the last step.

    MuJoCo's contact frame has the normal as its first row, pointing from ``geom1`` to
    ``geom2``; ``mj_contactForce`` gives the force on ``geom2`` in that frame (normal,
    tangent 1, tangent 2, then torsional and rolling torques when ``condim`` > 3).

    Args:
        m, d: MuJoCo model and data.
        sole_of_geom: geom id -> sole index, for every geom of every sole.
        origins: sole frame origins (n_soles, 3) in the world, metres.
        ground: the ground's geom id.

    Returns:
        (n_soles, 6): force (N) then torque about the sole frame's origin (N·m), world frame.
    """
    out = np.zeros((len(origins), 6))
    f6 = np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        if c.geom1 == ground:
            s, sign = sole_of_geom.get(c.geom2), 1.0
        elif c.geom2 == ground:
            s, sign = sole_of_geom.get(c.geom1), -1.0
        else:
            continue
        if s is None:
            continue
        mujoco.mj_contactForce(m, d, i, f6)
        frame = c.frame.reshape(3, 3)
        f = sign * (frame.T @ f6[:3])
        out[s, :3] += f
        out[s, 3:] += np.cross(c.pos - origins[s], f) + sign * (frame.T @ f6[3:])
    return out
