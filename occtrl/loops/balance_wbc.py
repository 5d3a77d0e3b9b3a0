"""The whole-body inverse dynamics a standing humanoid balances with, and its support polygon.

Both balance controllers of :mod:`occtrl.loops` (:class:`~occtrl.loops.ComPDBalance`,
:class:`~occtrl.loops.MPCBalance`) run the same inverse dynamics built here at every plant
step; they differ only in the references they give its tasks. The feet are its contacts
(wrench cones, CoP in each sole, torque and joint limits hard at every level) and its
levels are, by ``momentum_damping``:

- ``None``: ``[CoM, torso orientation] > [posture]``: the torso held upright at the top
  level, so the centroidal angular momentum a push puts in is taken out by the ground at
  once (through the CoP: the ankle's reach is shared with the CoM);
- a rate ``K_L`` (1/s): ``[CoM, centroidal angular momentum] > [torso orientation,
  posture]``: the momentum follows its reference (zero, or the balance MPC's plan) with
  ``L' = L'_ref - K_L (L - L_ref)``; the torso comes back upright below it.
"""

from __future__ import annotations

import numpy as np

from ..control import SupportPolygon
from ..exceptions import InputError
from ..ik import ComTask, FrameTask, PostureTask
from ..inverse_dynamics import AccelerationTask, CentroidalMomentumTask, InverseDynamics, SoleContact
from ..sim import MujocoPlant

#: friction of the inverse dynamics' pyramids: half the plant's (MuJoCo's pyramidal cone of 1.0)
FRICTION = 0.5
#: the torso orientation and posture tasks' stiffness, 1/s^2 (critically damped)
TORSO_STIFFNESS = POSTURE_STIFFNESS = 100.0


def sole_polygon(plant: MujocoPlant, q: np.ndarray | None = None) -> SupportPolygon:
    """The hull of the plant's sole rectangles at ``q`` (nq,) (default the standing pose),
    world frame, metres."""
    q = plant.q0 if q is None else q
    robot, soles = plant.robot, plant.plant_model.soles
    X = [robot.frame_placement(q, s.frame) for s in soles]
    centers = np.array([x.act(s.center) for x, s in zip(X, soles)])
    return SupportPolygon.from_rectangles(centers, np.array([x.rotation for x in X]), np.array([s.half_size for s in soles]))


def standing_wbc(
    plant: MujocoPlant, com_stiffness: float, momentum_damping: float | None = None
) -> tuple[InverseDynamics, AccelerationTask, CentroidalMomentumTask | None]:
    """The balance inverse dynamics on the plant's soles (see the module docstring).

    Args:
        plant: the plant (its twin robot, soles and standing pose).
        com_stiffness: the CoM task's stiffness, 1/s^2 (critically damped), target the
            standing CoM.
        momentum_damping: None (torso orientation at the top level) or the centroidal
            angular momentum task's rate K_L, 1/s (>= 0).

    Returns:
        the inverse dynamics, its CoM task and its momentum task (None without one).

    Raises:
        InputError: a negative stiffness or damping.
    """
    if not (np.isfinite(com_stiffness) and com_stiffness >= 0):
        raise InputError(f"standing_wbc: com_stiffness must be >= 0 1/s^2, got {com_stiffness!r}")
    if momentum_damping is not None and not (np.isfinite(momentum_damping) and momentum_damping >= 0):
        raise InputError(f"standing_wbc: momentum_damping must be None or >= 0 1/s, got {momentum_damping!r}")
    robot = plant.robot
    soles = [SoleContact.from_sole(s, friction=FRICTION) for s in plant.plant_model.soles]
    com = AccelerationTask(ComTask(robot, target=robot.com(plant.q0)), stiffness=com_stiffness)
    torso = AccelerationTask(FrameTask(robot, "torso_2_link", mask="orientation"), stiffness=TORSO_STIFFNESS)
    posture = AccelerationTask(PostureTask(robot, plant.q0), stiffness=POSTURE_STIFFNESS)
    if momentum_damping is None:
        return InverseDynamics(robot, soles, [[com, torso], [posture]]), com, None
    momentum = CentroidalMomentumTask(robot, damping=momentum_damping)
    return InverseDynamics(robot, soles, [[com, momentum], [torso, posture]]), com, momentum
