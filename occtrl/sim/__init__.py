"""The physical plant: MuJoCo simulation of a humanoid from the URDF ``occtrl.robots`` loads.

Conventions (everything in and out of the plant):

- state ``x = [q, v]`` in Pinocchio's coordinates: ``q`` (nq,) with the base position and
  quaternion x, y, z, w; ``v`` (nv,) with the base linear and angular velocity in the base
  frame (:class:`StateMap` converts from and to MuJoCo's ``qpos``/``qvel``);
- controls ``tau`` (na,) = (nv - 6,) joint torques in N·m in the order of ``v[6:]``,
  clamped by the plant to the URDF effort limits;
- controllers are callables ``tau = controller(t, x)`` (t in seconds);
- contact wrenches per sole (n_soles, 6): force in N then torque in N·m about the sole
  frame's origin, world frame;
- time step 1 ms (1 kHz) unless told; SI units throughout.

Example::

    from occtrl.sim import MujocoPlant, StandingPD, run
    plant = MujocoPlant("talos")
    trajectory = run(plant, StandingPD(plant.robot), duration=2.0)
    trajectory.save("trajectory.npz")
"""

from .contact_wrench import ground_pairs, sole_wrenches
from .fall_detector import FallDetector
from .plant import MujocoPlant, PlantSnapshot
from .plant_model import PlantModel, build_plant_model
from .push import Push
from .push_protocol import PushProtocol
from .run import Controller, run
from .sole_geometry import SoleGeometry
from .standing_pd import StandingPD, static_torques
from .state_map import StateMap
from .trajectory import Trajectory

__all__ = [
    "Controller",
    "FallDetector",
    "MujocoPlant",
    "PlantModel",
    "PlantSnapshot",
    "Push",
    "PushProtocol",
    "SoleGeometry",
    "StandingPD",
    "StateMap",
    "Trajectory",
    "build_plant_model",
    "ground_pairs",
    "run",
    "sole_wrenches",
    "static_torques",
]
