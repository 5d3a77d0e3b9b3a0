"""The centroidal quantities of a recorded plant run: CoM, its velocity and the measured CoP."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..sim import MujocoPlant, Trajectory


def centroidal_path(plant: MujocoPlant, trajectory: Trajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """CoM (T, 3), CoM velocity (T, 3) and the measured CoP (T, 2) of a recorded run, metres.

    The CoP is that of the total ground wrench, from the soles' recorded wrenches (world
    frame, about each sole frame's origin), on the ground plane ``z = 0``: ``p = [-M_y, M_x]
    / f_z`` with ``M`` the moment about the world origin; NaN below 1 N of normal force.
    """
    robot, soles = plant.robot, plant.plant_model.soles
    data = robot.model.createData()
    T = len(trajectory.t)
    com, vcom, cop = np.empty((T, 3)), np.empty((T, 3)), np.full((T, 2), np.nan)
    for k in range(T):
        q, v = trajectory.q[k], trajectory.v[k]
        pin.centerOfMass(robot.model, data, q, v)
        com[k], vcom[k] = data.com[0], data.vcom[0]
        f = trajectory.contact_forces[k]
        origins = np.array([robot.frame_placement(q, s.frame).translation for s in soles])
        moment = (f[:, 3:] + np.cross(origins, f[:, :3])).sum(axis=0)  # about the world origin
        fz = f[:, 2].sum()
        if fz > 1.0:
            cop[k] = np.array([-moment[1], moment[0]]) / fz
    return com, vcom, cop
