"""The physical tracking loop: task-space policy -> whole-body inverse dynamics -> MuJoCo plant."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from ..exceptions import InputError
from ..inverse_dynamics import AccelerationTask, InverseDynamics
from ..robots.joint_friction import JointFriction
from ..sim import MujocoPlant, PlantSnapshot, Push, run
from .frame_points import FramePoints
from .kinematic_loop import driven_levels, position_frames
from .loop_run import LoopRun
from .task_policy import TaskPolicy
from .task_reference import TaskReference

_STATUS = ("solved", "inaccurate", "relaxed_hard", "failed")


@dataclass(frozen=True, eq=False)
class LoopSnapshot:
    """A physical loop's state at one step: the plant's, the reference in force and what
    the inverse dynamics carries between steps (:meth:`PhysicalLoop.run` ``snapshot_at``)."""

    t: float
    plant: PlantSnapshot
    reference: TaskReference | None
    last_tau: np.ndarray
    working_set: dict[int, int]
    contact_poses: tuple


class TrackingController:
    """``tau = controller(t, x)`` for :func:`occtrl.sim.run`: the policy's reference (asked
    again when it expires, from the measured task state) read at ``t``, set on the driven
    :class:`~occtrl.inverse_dynamics.AccelerationTask` (reference, velocity, feed-forward,
    and the reference's gains when it has them), then one inverse-dynamics step.

    Per step it logs the reference, the commanded torques (compensation of the joint
    friction included) and the step's report; snapshots are taken at the first step at or
    after each time of ``snapshot_at``.
    """

    def __init__(self, loop: PhysicalLoop, policy: TaskPolicy, steps: int, snapshot_at: Iterable[float] = ()) -> None:
        self.loop, self.policy = loop, policy
        d, na = loop.points.dim, loop.wbc.robot.nv - 6
        self.reference: TaskReference | None = None
        self.ref_p, self.ref_v = np.zeros((steps, d)), np.zeros((steps, d))
        self.tau, self.step_time = np.zeros((steps, na)), np.full(steps, np.nan)
        self.relaxed, self.status = np.zeros(steps, dtype=bool), np.zeros(steps, dtype=np.int8)
        self.calls = 0
        self.pending = sorted(float(s) for s in snapshot_at)
        self.snapshots: list[LoopSnapshot] = []

    def _snapshot(self, t: float) -> LoopSnapshot:
        ws = self.loop.wbc.workspace
        return LoopSnapshot(t, self.loop.plant.snapshot(), self.reference, ws.last_tau.copy(), dict(ws.working_set), tuple(ws.contact_poses))

    def _apply_gains(self, ref: TaskReference) -> None:
        if ref.stiffness is None:
            return
        for task, sl in zip(self.loop.tasks, self.loop.slices):
            kd = None if ref.damping is None else ref.damping[sl, sl]
            task.set_gains(ref.stiffness[sl, sl], kd)

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        loop = self.loop
        while self.pending and t >= self.pending[0] - 1e-9:
            self.pending.pop(0)
            self.snapshots.append(self._snapshot(t))
        nq = loop.wbc.robot.nq
        if self.reference is None or t >= self.reference.t1 - 1e-9:
            p, pd = loop.points.measure(x[:nq], x[nq:])
            self.reference = self.policy(t, np.concatenate([p, pd]))
            loop.check_gains(self.reference)
            self._apply_gains(self.reference)
        p, v, a = self.reference.at(t)
        for task, sl in zip(loop.tasks, loop.slices):
            task.set_reference(p[sl], v[sl], a[sl])
        tau = loop.wbc(t, x)
        info, i = loop.wbc.info, self.calls
        if loop.friction is not None:
            tau = np.clip(tau + loop.friction.torque(x[nq:], info.dv), -loop.wbc.effort_limit, loop.wbc.effort_limit)
        if i < len(self.tau):
            self.ref_p[i], self.ref_v[i], self.tau[i] = p, v, tau
            self.step_time[i], self.relaxed[i] = info.step_time, any(info.relaxed[k] for k in loop.driven_levels)
            self.status[i] = _STATUS.index(info.status) if info.status in _STATUS else len(_STATUS) - 1
        self.calls += 1
        return tau


class PhysicalLoop:
    """Close a task-space policy on the MuJoCo plant through the whole-body inverse dynamics.

    At every plant step (1 kHz) the driven tasks get the policy's reference at that time
    (the policy is asked again, from the measured frame positions and ``J v``, when its
    reference expires: at its own rate) and the inverse dynamics computes the torques the
    plant applies, plus, when the inverse dynamics does not model them
    (``InverseDynamics(joint_friction=False)``), the compensation of the URDF's joint damping
    and dry friction (:class:`JointFriction`, with a look-ahead on the motion the inverse
    dynamics asks for), within the torque limits; pushes act on the plant, falls end the
    run (:func:`occtrl.sim.run`). For compliant tasks the look-ahead matters: Talos drawing
    the Snake with the learned impedance (``hsmm_wbc_talos``) tracks to 3.9 mm RMS with it,
    11.9 mm with the inverse dynamics' own friction model (measured velocity only).

    Args:
        plant: the :class:`~occtrl.sim.MujocoPlant`.
        wbc: the :class:`~occtrl.inverse_dynamics.InverseDynamics` on ``plant.robot``.
        tasks: the driven :class:`~occtrl.inverse_dynamics.AccelerationTask` (each wrapping
            a FrameTask with mask ``"position"``), in the order of the policy's task space.
        friction: ``"auto"`` (the robot's :class:`JointFriction` unless the inverse dynamics
            models the friction itself), a :class:`JointFriction`, or None for none.

    Raises:
        InputError: a plant/inverse dynamics mismatch, tasks not in the hierarchy, or the
            friction compensated twice (a JointFriction and ``wbc.joint_friction``).
    """

    def __init__(self, plant: MujocoPlant, wbc: InverseDynamics, tasks: Sequence[AccelerationTask],
                 friction: JointFriction | None | str = "auto") -> None:  # fmt: skip
        if not isinstance(plant, MujocoPlant) or not isinstance(wbc, InverseDynamics):
            raise InputError("PhysicalLoop: expected an occtrl.sim.MujocoPlant and an occtrl.inverse_dynamics.InverseDynamics")
        if wbc.robot is not plant.robot:
            raise InputError("PhysicalLoop: the inverse dynamics must run on plant.robot (the plant's twin)")
        held = {id(t) for level in wbc.levels for t in level}
        for t in tasks:
            if not isinstance(t, AccelerationTask) or id(t) not in held:
                raise InputError(f"PhysicalLoop: {getattr(t, 'name', t)!r} is not an AccelerationTask of the inverse dynamics")
        self.frames = position_frames(tasks, "PhysicalLoop")
        self.plant, self.wbc, self.tasks = plant, wbc, list(tasks)
        self.points = FramePoints(plant.robot, self.frames)
        self.slices = [slice(3 * i, 3 * i + 3) for i in range(len(self.tasks))]
        self.driven_levels = driven_levels(wbc.levels, self.tasks)
        modelled = bool(getattr(wbc, "joint_friction", False))
        if friction == "auto":
            friction = None if modelled else JointFriction(plant.robot)
        if not (friction is None or isinstance(friction, JointFriction)):
            raise InputError(f"PhysicalLoop: friction must be 'auto', a JointFriction or None, got {friction!r}")
        if friction is not None and modelled:
            raise InputError("PhysicalLoop: the inverse dynamics already models the joint friction (joint_friction=True); "
                             "pass friction=None or build it with joint_friction=False")  # fmt: skip
        self.friction = friction

    def check_gains(self, ref: TaskReference) -> None:
        """A reference's gains must not couple two driven tasks (each task holds its own block)."""
        if ref.dim != self.points.dim:
            raise InputError(f"PhysicalLoop: the policy's reference has dimension {ref.dim}, the driven frames {self.points.dim}")
        for K in (ref.stiffness, ref.damping):
            if K is None:
                continue
            off = K.copy()
            for sl in self.slices:
                off[sl, sl] = 0.0
            if np.abs(off).max() > 0:
                raise InputError("PhysicalLoop: the reference's gains couple two driven tasks; each task takes its own (3, 3) block")

    def restore(self, snapshot: LoopSnapshot) -> None:
        """Put the plant and the inverse dynamics back in a snapshot's state."""
        ws = self.wbc.workspace
        self.plant.restore(snapshot.plant)
        ws.last_tau, ws.working_set, ws.contact_poses = snapshot.last_tau.copy(), dict(snapshot.working_set), list(snapshot.contact_poses)

    def run(self, policy: TaskPolicy, duration: float, pushes: Iterable[Push] = (), record_every: int = 1, progress: bool = False,
            snapshot_at: Iterable[float] = (), start: LoopSnapshot | None = None) -> tuple[LoopRun, list[LoopSnapshot]]:  # fmt: skip
        """Run for ``duration`` seconds from the plant's current state, or from ``start``.

        Args:
            policy: ``reference = policy(t, x)`` (:class:`TaskPolicy`), t plant time.
            duration: seconds (> 0).
            pushes: :class:`~occtrl.sim.Push` to schedule (start in plant time).
            record_every: record one step in this many.
            progress: print progress on stderr.
            snapshot_at: plant times (s) at which to take a :class:`LoopSnapshot`.
            start: continue from this snapshot (plant, reference, inverse-dynamics state).

        Returns:
            the :class:`LoopRun` (its ``trajectory`` has the reference and the commanded
            torques in ``extra``) and the snapshots taken.
        """
        if start is not None:
            self.restore(start)
        n = int(round(duration / self.plant.dt)) if np.isfinite(duration) and duration > 0 else 0
        ctrl = TrackingController(self, policy, max(n, 1), snapshot_at)
        if start is not None and start.reference is not None:
            ctrl.reference = start.reference
            ctrl._apply_gains(start.reference)
        tr = run(self.plant, ctrl, duration, pushes, record_every=record_every, progress=progress)
        rows = len(tr.t)
        pick = slice(0, ctrl.calls, record_every)
        logs = {k: getattr(ctrl, k)[pick][:rows] for k in ("ref_p", "ref_v", "tau", "step_time", "relaxed", "status")}
        tr.extra.update(reference_position=logs["ref_p"], reference_velocity=logs["ref_v"], tau_commanded=logs["tau"])
        P, Pd = self.points.along(tr.q, tr.v)
        status = tuple(_STATUS[s] for s in logs["status"])
        out = LoopRun("mujoco", tuple(self.frames), tr.t.copy(), tr.q.copy(), P, Pd, logs["ref_p"].copy(), logs["ref_v"].copy(),
                      logs["step_time"].copy(), logs["relaxed"].copy(), status, tr.realtime_factor, tr)  # fmt: skip
        return out, ctrl.snapshots
