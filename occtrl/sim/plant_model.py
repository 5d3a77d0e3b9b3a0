"""Build the MuJoCo model of a plant from the URDF that :func:`occtrl.robots.load` reads.

The URDF is parsed by MuJoCo's own importer (``mujoco.MjSpec``), so the masses, inertias
and joint placements are the file's, not a re-derivation. What the importer does not
make is added here: a free joint on the root link, a ground plane, one box per sole,
torque actuators, and the contact filter.

Contact filter (MuJoCo ``contype`` / ``conaffinity`` bits): robot geoms collide with the
ground only, never with each other. The raw collision meshes of the example-robot-data
humanoids interpenetrate at their reference poses (Talos at ``half_sitting``: thighs and
torso, arms and hips), and with self-collision on the robot is pushed apart and
collapses. ``self_collision=True`` instead keeps robot-robot contacts except between the
body pairs that already touch at the reference pose (MuJoCo ``<exclude>`` pairs), and
between parent and child bodies (MuJoCo's default).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from ..exceptions import DataFileError, InputError
from ..robots import Robot
from .sole_geometry import SoleGeometry, footprint
from .state_map import StateMap

#: ``contype``/``conaffinity`` bits: the ground collides with robot geoms, robot geoms with the ground.
GROUND_BIT, ROBOT_BIT = 1, 2
#: Sole boxes are this thick (m); their bottom face lies in the sole plane.
SOLE_THICKNESS = 0.01
CONTACTS = ("box", "mesh")
#: Floors (kg, kg m²) for bodies the URDF leaves massless or with a singular inertia
#: (an eigenvalue below ``SINGULAR_INERTIA``): MuJoCo refuses both, Pinocchio's twin gets the same values.
MIN_MASS, MIN_INERTIA, SINGULAR_INERTIA = 1e-3, 1e-6, 1e-12
_MJMINVAL = 1e-15  # MuJoCo's mjMINVAL
#: Sole normals this close (rad) are levelled together in the standing pose.
LEVEL_TOLERANCE = 0.02
#: Names the builder gives to what it adds.
ROOT_JOINT, GROUND = "root_joint", "ground"

#: What MuJoCo 4.1's mesh decoders read (binary STL, OBJ, MSH); others are read by Pinocchio.
_MUJOCO_MESH_EXT = (".stl", ".obj", ".msh")


def _urdf_text(urdf: Path, package_dirs: list[str]) -> str:
    """The URDF with absolute mesh paths and MuJoCo's compiler options inside ``<robot>``."""
    try:
        text = urdf.read_text(encoding="utf-8")
    except OSError as exc:
        raise DataFileError(f"{urdf}: cannot read the URDF ({exc})") from None
    share = package_dirs[0] if package_dirs else str(urdf.parent)

    def absolute(m: re.Match) -> str:
        name = m.group(2)
        if name.startswith("package://"):
            name = str(Path(share) / name[len("package://") :])
        elif not Path(name).is_absolute():
            name = str(urdf.parent / name)
        return f"{m.group(1)}{name}{m.group(3)}"

    text = re.sub(r'(filename\s*=\s*")([^"]*)(")', absolute, text)
    options = '<mujoco><compiler strippath="false" discardvisual="true" fusestatic="true" balanceinertia="false"/></mujoco>'
    if "</robot>" not in text:
        raise DataFileError(f"{urdf}: not a URDF (no </robot>)")
    return text.replace("</robot>", options + "</robot>", 1)


def _mujoco_reads(path: str) -> bool:
    """True when MuJoCo's decoders read this mesh file (binary STL is sized 84 + 50 n)."""
    p = Path(path)
    if p.suffix.lower() not in _MUJOCO_MESH_EXT:
        return False
    if p.suffix.lower() == ".stl" and p.is_file():
        size = p.stat().st_size
        with p.open("rb") as f:
            head = f.read(84)
        n = int.from_bytes(head[80:84], "little") if len(head) == 84 else -1
        return size == 84 + 50 * n
    return True


def _fallback_meshes(spec: mujoco.MjSpec, robot, urdf: Path) -> None:
    """Give meshes MuJoCo cannot decode (Collada, ASCII STL) the vertices Pinocchio's
    loader reads from the same files (MuJoCo collides with their convex hull anyway)."""
    todo = [m for m in spec.meshes if m.file and not _mujoco_reads(m.file)]
    if not todo:
        return
    verts: dict[tuple[str, tuple[float, ...]], np.ndarray] = {}
    try:
        objects = robot.collision_model.geometryObjects
    except (ValueError, RuntimeError) as exc:  # Pinocchio's loader: "Mesh ... could not be found."
        raise DataFileError(f"{urdf}: mesh {todo[0].file} can be read neither by MuJoCo nor by Pinocchio ({exc})") from None
    for obj in objects:
        geometry = obj.geometry
        points = getattr(geometry, "vertices", None) or getattr(geometry, "points", None)  # BVH mesh, convex
        if points is not None and obj.meshPath:
            key = (str(Path(obj.meshPath).resolve()), tuple(np.round(obj.meshScale, 9)))
            verts[key] = np.array(points(), dtype=float)  # already scaled by the loader
    for mesh in todo:
        key = (str(Path(mesh.file).resolve()), tuple(np.round(mesh.scale, 9)))
        v = verts.get(key)
        if v is None or len(v) < 4:
            raise DataFileError(f"{urdf}: mesh {mesh.file} can be read neither by MuJoCo nor by Pinocchio")
        mesh.file = ""
        mesh.scale = [1.0, 1.0, 1.0]
        mesh.uservert = v.ravel().tolist()


def _load_spec(robot) -> mujoco.MjSpec:
    urdf = Path(robot.urdf)
    text = _urdf_text(urdf, robot.package_dirs)
    try:
        spec = mujoco.MjSpec.from_string(text)
    except Exception as exc:  # MuJoCo raises ValueError with its parser's message
        raise DataFileError(f"{urdf}: MuJoCo cannot read this URDF: {_first_line(exc)}") from None
    _fallback_meshes(spec, robot, urdf)
    return spec


def _first_line(exc: BaseException) -> str:
    return str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__


def compile_spec(spec: mujoco.MjSpec, urdf: Path | str) -> mujoco.MjModel:
    """``spec.compile()`` with MuJoCo's error turned into one line naming the URDF."""
    try:
        return spec.compile()
    except Exception as exc:
        raise DataFileError(f"{urdf}: MuJoCo cannot build a model from this URDF: {' '.join(str(exc).split())}") from None


# ---------------------------------------------------------------------- inertias
def _inertia_matrix(body: mujoco.MjsBody) -> np.ndarray:
    """A spec body's rotational inertia (3, 3) about its centre of mass, in the link frame."""
    F = np.array(body.fullinertia, dtype=float)
    if not np.isnan(F[0]):
        return np.array([[F[0], F[3], F[4]], [F[3], F[1], F[5]], [F[4], F[5], F[2]]])
    quat = np.array(body.iquat, dtype=float)
    mujoco.mju_normalize4(quat)
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, quat)
    R = R.reshape(3, 3)
    return R @ np.diag(np.asarray(body.inertia, dtype=float)) @ R.T


def _static_mass(body: mujoco.MjsBody) -> float:
    """Mass of a body and of the descendants welded to it (no joint between), kg."""
    return float(body.mass) + sum(_static_mass(c) for c in body.bodies if not list(c.joints))


def _regularize(spec: mujoco.MjSpec, pin_model, root: str) -> tuple[str, ...]:
    """Floor the masses and inertias MuJoCo refuses, in the spec and in the Pinocchio twin.

    A moving body (with a joint, or the root) whose welded mass is below ``MIN_MASS`` gets
    ``MIN_MASS`` at its origin with inertia ``MIN_INERTIA`` I₃; an inertia with an
    eigenvalue below ``SINGULAR_INERTIA`` (a welded body's: not positive, which MuJoCo's
    parser refuses before fusing it) gets its eigenvalues raised to ``MIN_INERTIA``.

    Returns:
        the names of the bodies changed.
    """
    changed = []
    for body in spec.bodies[1:]:
        moving = bool(list(body.joints)) or body.name == root
        delta = None
        if moving and _static_mass(body) < MIN_MASS:
            delta = pin.Inertia(MIN_MASS, np.zeros(3), MIN_INERTIA * np.eye(3))
            body.mass, body.ipos, body.iquat = MIN_MASS, [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]
            body.fullinertia = [MIN_INERTIA] * 3 + [0.0] * 3
        elif body.mass > 0 and (moving or not np.isnan(body.fullinertia[0])):  # (MuJoCo checks full tensors only)
            I = _inertia_matrix(body)
            w, V = np.linalg.eigh(0.5 * (I + I.T))
            if w.min() < (SINGULAR_INERTIA if moving else _MJMINVAL):
                J = V @ np.diag(np.maximum(w, MIN_INERTIA)) @ V.T
                delta = pin.Inertia(0.0, np.array(body.ipos, dtype=float), J - I)
                body.fullinertia = [J[0, 0], J[1, 1], J[2, 2], J[0, 1], J[0, 2], J[1, 2]]
        if delta is None:
            continue
        body.explicitinertial = True
        if not pin_model.existFrame(body.name):
            raise InputError(f"body {body.name!r} needs a mass/inertia floor but has no frame in the Pinocchio model")
        frame = pin_model.frames[pin_model.getFrameId(body.name)]
        pin_model.inertias[frame.parentJoint] = pin_model.inertias[frame.parentJoint] + frame.placement.act(delta)
        changed.append(body.name)
    return tuple(changed)


# ---------------------------------------------------------------------- the model
@dataclass(frozen=True)
class PlantModel:
    """A compiled MuJoCo model of a robot and the facts the plant needs about it.

    Attributes:
        model: the MuJoCo model (free joint ``root_joint``, ground ``ground``, one motor per
            joint with a positive URDF effort, in Pinocchio's order, named after the joint).
        robot: the Pinocchio twin: the robot it was built from, with the mass and inertia
            floors of ``regularized`` applied (none for Talos and G1).
        state_map: the (q, v) mapping between the two.
        soles: contact rectangle and geoms of each sole.
        q0: standing configuration (Pinocchio, nq): the robot's reference pose with the
            lowest sole corner on the ground.
        contact: ``"box"`` or ``"mesh"``.
        self_collision: whether robot-robot contacts are on.
        regularized: bodies whose mass or inertia was floored (see ``MIN_MASS``, ``MIN_INERTIA``).
        excluded: body pairs excluded from self-collision (touching at ``q0``).
    """

    model: mujoco.MjModel
    robot: Robot
    state_map: StateMap
    soles: tuple[SoleGeometry, ...]
    q0: np.ndarray
    contact: str
    self_collision: bool
    regularized: tuple[str, ...]
    excluded: tuple[tuple[str, str], ...]

    def body_of_frame(self, frame: str | int) -> tuple[int, pin.SE3]:
        """MuJoCo body id carrying a Pinocchio frame (common name, URDF name or frame index),
        and the frame's placement in that body."""
        return _body_of_frame(self.model, self.robot, frame)


def _body_of_frame(m: mujoco.MjModel, robot: Robot, name: str | int) -> tuple[int, pin.SE3]:
    """MuJoCo bodies are the Pinocchio joints' child links (welded links are fused into them)."""
    frame = robot.model.frames[name if isinstance(name, int) else robot.frame_id(name)]
    j = frame.parentJoint
    if j == 1:
        body = m.jnt_bodyid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, ROOT_JOINT)]
    else:
        body = m.jnt_bodyid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, robot.model.names[j])]
    return int(body), frame.placement


def _prepare(robot: Robot, friction: float, dt: float, self_collision: bool) -> tuple[mujoco.MjSpec, Robot, tuple[str, ...]]:
    if not robot.floating_base:
        raise InputError(f"{robot.name}: the MuJoCo plant needs a floating-base robot (free-flyer root)")
    spec = _load_spec(robot)
    twin = Robot(robot.name, robot.model.copy(), robot.q0, robot.frames, robot.urdf, robot.package_dirs)
    root = spec.worldbody.first_body()
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    regularized = _regularize(spec, twin.model, root.name)
    twin.data = twin.model.createData()
    root.add_freejoint(name=ROOT_JOINT)
    spec.option.timestep = dt
    spec.option.gravity = np.asarray(robot.model.gravity.linear, dtype=float)
    for body in spec.bodies[1:]:
        for g in body.geoms:
            g.contype, g.conaffinity = ROBOT_BIT, GROUND_BIT | (ROBOT_BIT if self_collision else 0)
            g.condim, g.friction = 3, [friction, 0.005, 0.0001]
    spec.worldbody.add_geom(
        name=GROUND, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 1.0], contype=GROUND_BIT, conaffinity=ROBOT_BIT,
        condim=3, friction=[friction, 0.005, 0.0001],
    )  # fmt: skip
    effort = np.asarray(twin.model.effortLimit[6:], dtype=float)
    for j in range(2, twin.model.njoints):
        name, e = twin.model.names[j], float(effort[j - 2])
        if not e > 0:
            continue  # an effort of 0 in the URDF: a passive joint (Romeo's fingers)
        act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_motor()
        act.ctrllimited = act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.ctrlrange = act.forcerange = [-e, e]
    return spec, twin, regularized


def _soles(m: mujoco.MjModel, robot: Robot, q0: np.ndarray, feet: tuple[str, ...]) -> list[tuple[str, int, pin.SE3, np.ndarray, np.ndarray]]:
    """(foot, body, frame-in-body placement, center, half_size) of each foot, from its collision geometry."""
    smap = StateMap(m, robot.model)
    d = mujoco.MjData(m)
    d.qpos[:] = smap.q_to_mujoco(q0)
    mujoco.mj_kinematics(m, d)
    out = []
    for foot in feet:
        b, X = _body_of_frame(m, robot, foot)
        geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == b]
        if not geoms:
            raise InputError(f"{robot.name}: {foot} ({robot.frame_name(foot)}) has no collision geometry to stand on")
        Rb = d.xmat[b].reshape(3, 3)
        center, half = footprint(m, d, (Rb @ X.rotation, d.xpos[b] + Rb @ X.translation), geoms)
        out.append((foot, b, X, center, half))
    return out


def _touching_pairs(m: mujoco.MjModel, qpos: np.ndarray) -> set[tuple[str, str]]:
    """Body pairs whose geoms touch or overlap at ``qpos`` (robot geoms only)."""
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    mujoco.mj_forward(m, d)
    ground = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, GROUND)
    pairs = set()
    for c in d.contact[: d.ncon]:
        if ground not in (c.geom1, c.geom2):
            a, b = (m.body(m.geom_bodyid[g]).name for g in (c.geom1, c.geom2))
            pairs.add((min(a, b), max(a, b)))
    return pairs


def build_plant_model(
    robot: Robot,
    contact: str = "box",
    self_collision: bool = False,
    dt: float = 1e-3,
    friction: float = 1.0,
    feet: tuple[str, ...] = ("left_foot", "right_foot"),
) -> PlantModel:
    """Build the MuJoCo model of a floating-base robot.

    Args:
        robot: from :func:`occtrl.robots.load` (its URDF is read again by MuJoCo).
        contact: ``"box"``: one box per sole (its bottom face is the sole rectangle measured
            from the foot's collision geometry; the foot's own geometry is not in contact);
            ``"mesh"``: the foot's collision geometry itself touches the ground.
        self_collision: keep robot-robot contacts (except pairs touching at the standing pose).
        dt: time step in seconds.
        friction: Coulomb friction coefficient of every contact.
        feet: common names of the soles' frames.

    Raises:
        DataFileError: naming the URDF (and the mesh) when MuJoCo cannot load it.
        InputError: on a fixed-base robot, a bad option, or a foot without collision geometry.
    """
    if contact not in CONTACTS:
        raise InputError(f"contact: expected one of {CONTACTS}, got {contact!r}")
    if not (np.isfinite(dt) and 0 < dt <= 0.01):
        raise InputError(f"dt: expected a time step in (0, 0.01] s, got {dt!r}")
    if not (np.isfinite(friction) and friction > 0):
        raise InputError(f"friction: expected a positive coefficient, got {friction!r}")
    spec, twin, regularized = _prepare(robot, friction, dt, self_collision)
    m = compile_spec(spec, robot.urdf)
    found = _soles(m, twin, np.array(twin.q0), feet)
    if contact == "box":
        for foot, b, X, center, half in found:
            body = spec.body(m.body(b).name)
            for g in body.geoms:
                g.contype = g.conaffinity = 0
            box = body.add_geom(name=f"{foot}_sole", type=mujoco.mjtGeom.mjGEOM_BOX, size=[half[0], half[1], 0.5 * SOLE_THICKNESS])
            box.pos = X.translation + X.rotation @ (center + [0.0, 0.0, 0.5 * SOLE_THICKNESS])
            box.quat = pin.Quaternion(X.rotation).coeffs()[[3, 0, 1, 2]]
            box.contype, box.conaffinity = ROBOT_BIT, GROUND_BIT | (ROBOT_BIT if self_collision else 0)
            box.condim, box.friction = 3, [friction, 0.005, 0.0001]
        m = compile_spec(spec, robot.urdf)
    q0 = _standing(m, twin, found)
    excluded: tuple[tuple[str, str], ...] = ()
    if self_collision:
        excluded = tuple(sorted(_touching_pairs(m, StateMap(m, twin.model).q_to_mujoco(q0))))
        for a, b in excluded:
            spec.add_exclude(bodyname1=a, bodyname2=b)
        m = compile_spec(spec, robot.urdf)
    soles = []
    for foot, b, _, center, half in found:
        if contact == "box":
            geoms = (mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{foot}_sole"),)
        else:
            geoms = tuple(g for g in range(m.ngeom) if m.geom_bodyid[g] == b)
        soles.append(SoleGeometry(foot, twin.frame_name(foot), center, half, geoms))
    q0.setflags(write=False)
    return PlantModel(m, twin, StateMap(m, twin.model), tuple(soles), q0, contact, self_collision, regularized, excluded)


def _standing(m: mujoco.MjModel, robot: Robot, found: list) -> np.ndarray:
    """The robot's reference pose with flat feet on the ground.

    When both sole normals agree (within ``LEVEL_TOLERANCE``), the whole robot is turned
    about its base origin so they point up (iCub's ``half_sitting`` tilts them 3.6 deg);
    then the base is raised or lowered so the lowest sole corner is at z = 0.
    """
    q0 = np.array(robot.q0, dtype=float)
    normals = [robot.frame_placement(q0, foot).rotation[:, 2] for foot, *_ in found]
    if max(np.arccos(np.clip(normals[0] @ n, -1.0, 1.0)) for n in normals) < LEVEL_TOLERANCE:
        n = np.mean(normals, axis=0)
        n /= np.linalg.norm(n)
        axis = np.cross(n, [0.0, 0.0, 1.0])
        if np.linalg.norm(axis) > 1e-12:
            angle = np.arctan2(np.linalg.norm(axis), n[2])
            R = pin.exp3(axis / np.linalg.norm(axis) * angle)
            base = pin.XYZQUATToSE3(q0[:7])
            q0[3:7] = pin.SE3ToXYZQUAT(pin.SE3(R @ base.rotation, base.translation))[3:7]
    low = np.inf
    for foot, _, _, center, half in found:
        T = robot.frame_placement(q0, foot)
        corners = SoleGeometry(foot, "", center, half, ()).corners()
        low = min(low, float((corners @ T.rotation.T + T.translation)[:, 2].min()))
    q0[2] -= low
    return q0
