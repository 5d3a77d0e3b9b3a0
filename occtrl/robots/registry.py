"""Robots shipped by the ``example-robot-data`` package (no Python loader is shipped with
its PyPI wheel: the URDF, SRDF and meshes are read from its ``share`` folder)."""

from __future__ import annotations

import os
import site
import sys
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..exceptions import DataFileError, InputError, UnknownNameError
from .robot import Robot


@dataclass(frozen=True)
class RobotSpec:
    """Where a robot's files are and how its frames are called."""

    urdf: str
    srdf: str | None
    pose: str | None
    frames: dict[str, str]
    floating_base: bool = True
    #: joint-name -> angle (rad) for a reference pose when the SRDF has none
    standing: dict[str, float] = field(default_factory=dict)
    description: str = ""


_G1_STANDING = {
    f"{s}_{j}": v
    for s in ("left", "right")
    for j, v in (
        ("hip_pitch_joint", -0.312),
        ("knee_joint", 0.669),
        ("ankle_pitch_joint", -0.363),
        ("shoulder_pitch_joint", 0.2),
        ("elbow_joint", 0.6),
    )
} | {"left_shoulder_roll_joint": 0.2, "right_shoulder_roll_joint": -0.2}

SPECS: dict[str, RobotSpec] = {
    "talos": RobotSpec(
        "talos_data/robots/talos_reduced.urdf",
        "talos_data/srdf/talos.srdf",
        "half_sitting",
        {
            "left_hand": "gripper_left_base_link",
            "right_hand": "gripper_right_base_link",
            "left_foot": "left_sole_link",
            "right_foot": "right_sole_link",
            "head": "head_2_link",
            "base": "base_link",
            "torso": "torso_2_link",
        },
        description="PAL Talos humanoid (reduced: 32 actuated joints)",
    ),
    "g1": RobotSpec(
        "g1_description/urdf/g1_29dof_rev_1_0.urdf",
        None,
        None,
        {
            "left_hand": "left_rubber_hand",
            "right_hand": "right_rubber_hand",
            "left_foot": "left_ankle_roll_link",
            "right_foot": "right_ankle_roll_link",
            "head": "head_link",
            "base": "pelvis",
            "torso": "torso_link",
        },
        standing=_G1_STANDING,
        description="Unitree G1 humanoid, 29 DoF (no SRDF: knees-bent standing pose defined here)",
    ),
    "icub": RobotSpec(
        "icub_description/robots/icub_reduced.urdf",
        "icub_description/srdf/icub.srdf",
        "half_sitting",
        {
            "left_hand": "l_hand",
            "right_hand": "r_hand",
            "left_foot": "l_sole",
            "right_foot": "r_sole",
            "head": "head",
            "base": "root_link",
            "torso": "chest",
        },
        description="iCub humanoid (reduced)",
    ),
    "romeo": RobotSpec(
        "romeo_description/urdf/romeo.urdf",
        "romeo_description/srdf/romeo.srdf",
        "half_sitting",
        {
            "left_hand": "l_wrist",
            "right_hand": "r_wrist",
            "left_foot": "l_sole",
            "right_foot": "r_sole",
            "head": "gaze",
            "base": "base_link",
            "torso": "torso",
        },
        description="Aldebaran Romeo humanoid",
    ),
    "simple_humanoid": RobotSpec(
        "simple_humanoid_description/urdf/simple_humanoid.urdf",
        "simple_humanoid_description/srdf/simple_humanoid.srdf",
        "half_sitting",
        {
            "left_hand": "l_wrist",
            "right_hand": "r_wrist",
            "left_foot": "l_ankle",
            "right_foot": "r_ankle",
            "head": "torso",
            "base": "base_link",
            "torso": "torso",
        },
        description="simple humanoid (primitive shapes, no meshes)",
    ),
    "panda": RobotSpec(
        "panda_description/urdf/panda.urdf",
        "panda_description/srdf/panda.srdf",
        "default",
        {"right_hand": "panda_hand_tcp", "left_hand": "panda_hand_tcp", "base": "panda_link0"},
        floating_base=False,
        description="Franka Emika Panda arm (fixed base)",
    ),
    "human": RobotSpec(
        "human_description/robots/human.urdf",
        None,
        None,
        {},
        description="human body model (to map human demonstrations onto, chapter section 2.1)",
    ),
}


@lru_cache(maxsize=1)
def robots_dir() -> Path:
    """``.../share/example-robot-data/robots`` of the installed example-robot-data package,
    or the folder named by the environment variable ``OCCTRL_ROBOTS_DIR`` (so that a peer
    run in another environment reads the very files this one does)."""
    override = os.environ.get("OCCTRL_ROBOTS_DIR")
    if override:
        if not Path(override).is_dir():
            raise DataFileError(f"OCCTRL_ROBOTS_DIR={override}: not a folder")
        return Path(override)
    candidates = [*site.getsitepackages(), site.getusersitepackages(), *sys.path]
    for base in candidates:
        p = Path(base) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if p.is_dir():
            return p
    raise DataFileError("example-robot-data is not installed (pip install example-robot-data)")


def names() -> list[str]:
    """Names :func:`load` accepts."""
    return list(SPECS)


def _human_frames(model: pin.Model) -> dict[str, str]:
    out = {}
    for common, keys in {
        "left_hand": ("left_hand", "LeftHand", "l_hand"),
        "right_hand": ("right_hand", "RightHand", "r_hand"),
        "left_foot": ("left_foot", "LeftFoot", "l_foot"),
        "right_foot": ("right_foot", "RightFoot", "r_foot"),
        "head": ("head", "Head"),
    }.items():
        for f in model.frames:
            if any(k.lower() in f.name.lower() for k in keys):
                out[common] = f.name
                break
    return out


@lru_cache(maxsize=16)
def _load_model(name: str) -> tuple[pin.Model, np.ndarray, dict[str, str], Path, str]:
    spec = SPECS[name]
    root = robots_dir()
    urdf = root / spec.urdf
    if not urdf.is_file():
        raise DataFileError(f"{urdf}: URDF missing from example-robot-data")
    if spec.floating_base:
        model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    else:
        model = pin.buildModelFromUrdf(str(urdf))
    q0 = pin.neutral(model)
    if spec.srdf is not None:
        pin.loadReferenceConfigurations(model, str(root / spec.srdf), False)
        if spec.pose in model.referenceConfigurations:
            q0 = np.array(model.referenceConfigurations[spec.pose])
    for joint, value in spec.standing.items():
        jid = model.getJointId(joint)
        if jid < model.njoints:
            q0[model.joints[jid].idx_q] = value
    # some SRDF poses (simple_humanoid's) lie outside their URDF's limits: clip them in
    lo = np.where(model.lowerPositionLimit < -1e300, -np.inf, model.lowerPositionLimit)
    hi = np.where(model.upperPositionLimit > 1e300, np.inf, model.upperPositionLimit)
    start = 7 if spec.floating_base else 0
    q0[start:] = np.clip(q0[start:], lo[start:], hi[start:])
    frames = dict(spec.frames) or _human_frames(model)
    if spec.floating_base and "left_foot" in frames and "right_foot" in frames:
        # stand on the ground: lowest foot frame at z = 0
        data = model.createData()
        pin.framesForwardKinematics(model, data, q0)
        z = min(data.oMf[model.getFrameId(frames[f])].translation[2] for f in ("left_foot", "right_foot"))
        q0[2] -= z
    return model, q0, frames, urdf, str(root.parent.parent)


def load(name: str) -> Robot:
    """Load a robot by name (see :func:`names`).

    The kinematic model is loaded now; visual and collision meshes on first use
    (``robot.visual_model``). Each call returns an independent ``Robot`` (own model copy).

    Raises:
        UnknownNameError: listing the nearest valid names.
    """
    if not isinstance(name, str):
        raise InputError(f"robots.load: the robot name must be a string, got {type(name).__name__} {name!r}"[:200])
    if name not in SPECS:
        raise UnknownNameError("robot", name, names())
    model, q0, frames, urdf, share = _load_model(name)
    return Robot(name, model.copy(), q0, frames, urdf, [share])
