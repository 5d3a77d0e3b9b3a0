"""The physical plant: a MuJoCo simulation of a humanoid, in Pinocchio's coordinates."""

from __future__ import annotations

import logging
from dataclasses import dataclass

import mujoco
import numpy as np

from ..exceptions import InputError
from ..robots import Robot, load
from .contact_wrench import ground_pairs, sole_wrenches
from .fall_detector import FallDetector
from .plant_model import GROUND, build_plant_model
from .push import Push

_LOG = logging.getLogger("occtrl.sim")


def _log_mujoco_warning(message: str) -> None:
    """MuJoCo's warnings go to the ``occtrl.sim`` logger. Its default handler appends them to
    ``MUJOCO_LOG.TXT`` in the working directory; the plant reports what they mean itself
    (a diverging step is a fall)."""
    _LOG.warning("MuJoCo: %s", message)


if mujoco.get_mju_user_warning() is None:  # a handler the user installed is kept
    mujoco.set_mju_user_warning(_log_mujoco_warning)

_INTEGRATORS = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
}
_DIVERGED = np.array([mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL], dtype=int)


@dataclass(frozen=True, eq=False)
class PlantSnapshot:
    """A :class:`MujocoPlant`'s state at one step (:meth:`MujocoPlant.snapshot`)."""

    state: np.ndarray
    step_index: int
    tau: np.ndarray
    fall_reason: str | None
    fall_time: float | None


class MujocoPlant:
    """A floating-base robot in MuJoCo, driven by joint torques, read in Pinocchio's (q, v).

    Everything the plant takes and gives is in Pinocchio's conventions (see
    :mod:`occtrl.sim.state_map`): ``q`` (nq,) with the base quaternion x, y, z, w; ``v``
    (nv,) with the base linear velocity in the base frame; ``tau`` (na,) = (nv - 6,) in the
    order of ``v[6:]``. The plant never applies more than the URDF effort limits: torques
    are clamped to ``±effort_limit`` (joints with a zero effort are passive).

    Args:
        robot: an occtrl robot or its name (``"talos"``, ``"g1"``, ``"icub"``, ``"romeo"``).
        contact: ``"box"`` (a box per sole) or ``"mesh"`` (the feet's collision meshes).
        self_collision: keep robot-robot contacts (see :mod:`occtrl.sim.plant_model`).
        dt: time step in seconds (1 ms: 1 kHz).
        friction: ground friction coefficient.
        integrator: ``"euler"`` (MuJoCo's semi-implicit Euler), ``"implicitfast"`` or ``"rk4"``.
        fall: fall criteria.

    Attributes:
        plant_model: the compiled model and its facts (soles, q0, twin robot).
        robot: the Pinocchio twin of the simulated robot (use it in controllers).
        model, data: MuJoCo's model and data.
        dt: time step (s). soles: sole names. q0: standing configuration (nq,).
        fall_reason, fall_time: why and when (s) the robot fell, None while standing.
    """

    def __init__(
        self,
        robot: Robot | str,
        contact: str = "box",
        self_collision: bool = False,
        dt: float = 1e-3,
        friction: float = 1.0,
        integrator: str = "euler",
        fall: FallDetector | None = None,
    ) -> None:
        if integrator not in _INTEGRATORS:
            raise InputError(f"integrator: expected one of {list(_INTEGRATORS)}, got {integrator!r}")
        robot = load(robot) if isinstance(robot, str) else robot
        self.plant_model = build_plant_model(robot, contact=contact, self_collision=self_collision, dt=dt, friction=friction)
        pm = self.plant_model
        self.model, self.robot, self.map, self.q0 = pm.model, pm.robot, pm.state_map, pm.q0
        self.model.opt.integrator = _INTEGRATORS[integrator]
        self.data = mujoco.MjData(self.model)
        self.dt = float(dt)
        self.fall_detector = fall or FallDetector()
        self.soles = tuple(s.name for s in pm.soles)
        sole_of_geom = np.full(self.model.ngeom, -1, dtype=int)
        for i, s in enumerate(pm.soles):
            sole_of_geom[list(s.geoms)] = i
        frames = [pm.body_of_frame(s.frame) for s in pm.soles]
        self._sole_bodies = np.array([b for b, _ in frames], dtype=int)
        self._sole_offsets = np.array([X.translation for _, X in frames])
        ground = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, GROUND)
        self._pairs = ground_pairs(self.model.ngeom, ground, sole_of_geom)
        self._forbidden = np.zeros((self.model.ngeom,) * 2, dtype=bool)  # ground and a robot geom but a sole's
        self._forbidden[ground, :] = self._forbidden[:, ground] = sole_of_geom < 0
        self._forbidden[ground, ground] = False
        self._base = int(self.model.jnt_bodyid[0])
        effort = np.array(self.robot.model.effortLimit[6:], dtype=float)
        effort[~(effort > 0)] = 0.0
        effort.setflags(write=False)
        self.effort_limit = effort
        self._actuated = np.flatnonzero(effort > 0)
        self._pushes: list[tuple[Push, int, np.ndarray]] = []
        self._pre = (np.empty(self.model.nq), np.empty(self.model.nv))
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self, q: np.ndarray | None = None, v: np.ndarray | None = None) -> None:
        """Time 0, no pushes, not fallen; state (q, v) (default: standing still at ``q0``)."""
        q = self.q0 if q is None else self._vector(q, self.robot.nq, "q")
        v = np.zeros(self.robot.nv) if v is None else self._vector(v, self.robot.nv, "v")
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = self.map.q_to_mujoco(q)
        quat = slice(self.map.base_qpos + 3, self.map.base_qpos + 7)
        self.data.qpos[quat] /= np.linalg.norm(self.data.qpos[quat])
        self.data.qvel[:] = self.map.v_to_mujoco(self.data.qpos, v)
        mujoco.mj_forward(self.model, self.data)
        self.step_index = 0
        self.tau = np.zeros(self.robot.nv - 6)
        self._pushes = []
        self.fall_reason: str | None = None
        self.fall_time: float | None = None
        self.standing_height = float(self.q0[2])

    def snapshot(self) -> PlantSnapshot:
        """The plant's whole state now (MuJoCo's integration state, warm start included,
        plant time, last torques, fall state): :meth:`restore` continues from it exactly as
        the plant would have. Scheduled pushes are not part of it."""
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        state = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, self.data, state, spec)
        state.setflags(write=False)
        return PlantSnapshot(state, self.step_index, self.tau.copy(), self.fall_reason, self.fall_time)

    def restore(self, snapshot: PlantSnapshot) -> None:
        """Return to a :meth:`snapshot` of this plant; no push is scheduled after it."""
        if not isinstance(snapshot, PlantSnapshot) or snapshot.state.shape != (mujoco.mj_stateSize(self.model, mujoco.mjtState.mjSTATE_INTEGRATION),):
            raise InputError("restore: expected a snapshot taken from this plant")
        mujoco.mj_setState(self.model, self.data, snapshot.state, mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_forward(self.model, self.data)
        self.step_index, self.tau = snapshot.step_index, snapshot.tau.copy()
        self.fall_reason, self.fall_time = snapshot.fall_reason, snapshot.fall_time
        self._pushes = []

    @staticmethod
    def _vector(x: np.ndarray, n: int, name: str) -> np.ndarray:
        a = np.asarray(x, dtype=float)
        if a.shape != (n,):
            raise InputError(f"{name}: expected shape ({n},), got {a.shape}")
        if not np.isfinite(a).all():
            raise InputError(f"{name}: non-finite value at index {int(np.flatnonzero(~np.isfinite(a))[0])}")
        return a

    @property
    def t(self) -> float:
        """Plant time in seconds."""
        return self.step_index * self.dt

    @property
    def q(self) -> np.ndarray:
        """Configuration (nq,), Pinocchio's convention."""
        return self.map.q_from_mujoco(self.data.qpos)

    @property
    def v(self) -> np.ndarray:
        """Velocity (nv,), Pinocchio's convention (base linear velocity in the base frame)."""
        return self.map.v_from_mujoco(self.data.qpos, self.data.qvel)

    @property
    def x(self) -> np.ndarray:
        """State (nq + nv,): ``[q, v]``."""
        return np.concatenate([self.q, self.v])

    @property
    def mass(self) -> float:
        """Total mass in kg."""
        return float(self.model.body_subtreemass[self._base])

    def com(self) -> np.ndarray:
        """Centre of mass (3,), metres, world frame (MuJoCo's, at the current state)."""
        return self.data.subtree_com[self._base].copy()

    # ------------------------------------------------------------------ pushes
    def push(self, push: Push) -> None:
        """Schedule a push (its ``start`` is plant time)."""
        if not isinstance(push, Push):
            raise InputError(f"push: expected an occtrl.sim.Push, got {type(push).__name__}")
        body, X = self.plant_model.body_of_frame(push.frame)
        self._pushes.append((push, body, np.asarray(X.translation, dtype=float)))

    def _apply_pushes(self) -> None:
        """Push wrenches of this step into ``xfrc_applied`` (a force at a body's centre of
        mass, world frame; MuJoCo maps it with this step's Jacobians)."""
        d = self.data
        d.xfrc_applied[:] = 0.0
        active = [p for p in self._pushes if p[0].active(self.step_index, self.dt)]
        if not active:
            return
        mujoco.mj_kinematics(self.model, d)  # the frames of this step's state (d holds the last step's)
        for push, body, offset in active:
            w = push.wrench(self.dt)
            lever = d.xmat[body].reshape(3, 3) @ offset + d.xpos[body] - d.xipos[body]
            d.xfrc_applied[body, :3] += w[:3]
            d.xfrc_applied[body, 3:] += w[3:] + np.cross(lever, w[:3])

    # ------------------------------------------------------------------ stepping
    def step(self, tau: np.ndarray) -> None:
        """Advance one time step with joint torques ``tau`` (na,) N·m (clamped to the limits).

        After the step, :meth:`sole_wrenches` and the fall check describe the contacts of
        this step (computed at the state it started from). A diverging simulation (MuJoCo's
        bad-acceleration warning) restores the state before the step and is recorded as a fall.
        """
        tau = np.asarray(tau, dtype=float)
        if tau.shape != self.effort_limit.shape:
            raise InputError(f"tau: expected shape {self.effort_limit.shape} (nv - 6), got {tau.shape}")
        if not np.isfinite(tau).all():
            bad = int(np.flatnonzero(~np.isfinite(tau))[0])
            raise InputError(f"tau: non-finite torque at t = {self.t:.3f} s, joint {self.robot.model.names[bad + 2]!r}")
        self.tau = np.clip(tau, -self.effort_limit, self.effort_limit)
        d = self.data
        d.ctrl[:] = self.tau[self._actuated]
        self._apply_pushes()
        self._pre[0][:], self._pre[1][:] = d.qpos, d.qvel
        warnings = d.warning.number[_DIVERGED]
        mujoco.mj_step(self.model, d)
        if (d.warning.number[_DIVERGED] != warnings).any() or not np.isfinite(d.qpos).all():
            d.qpos[:], d.qvel[:] = self._pre
            mujoco.mj_forward(self.model, d)
            self._fell(f"simulation diverged at t = {self.t:.3f} s")
            return
        self.step_index += 1
        if self.fall_reason is None:
            reason = self.fall_detector.check(self.model, d, float(d.qpos[self.map.base_qpos + 2]), self.standing_height, self._forbidden)
            if reason is not None:
                self._fell(reason)

    def _fell(self, reason: str) -> None:
        if self.fall_reason is None:
            self.fall_reason, self.fall_time = reason, self.t

    @property
    def fallen(self) -> bool:
        """Whether the fall detector has fired."""
        return self.fall_reason is not None

    def sole_wrenches(self) -> np.ndarray:
        """Ground wrench on each sole during the last step (n_soles, 6): force (N), then
        torque (N·m) about the sole frame's origin, world frame."""
        d = self.data
        R = d.xmat[self._sole_bodies].reshape(-1, 3, 3)
        origins = d.xpos[self._sole_bodies] + (R @ self._sole_offsets[:, :, None])[:, :, 0]
        return sole_wrenches(self.model, d, self._pairs, origins)

    def __repr__(self) -> str:
        pm = self.plant_model
        return f"MujocoPlant({self.robot.name!r}, contact={pm.contact!r}, dt={self.dt:g}, t={self.t:.3f})"
