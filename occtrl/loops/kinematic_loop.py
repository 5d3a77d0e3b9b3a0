"""The kinematic tracking loop: task-space policy -> strict IK -> integration of q."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from ..exceptions import InputError
from ..ik import IK, FrameTask
from ..progress import Progress
from .frame_points import FramePoints
from .loop_run import LoopRun
from .task_policy import TaskPolicy
from .task_reference import TaskReference


def position_frames(tasks: Sequence[object], owner: str) -> list[str]:
    """Frames of position-only frame tasks (bare or wrapped in ``.task``), checked."""
    frames = []
    for i, t in enumerate(tasks):
        inner = getattr(t, "task", t)
        if not isinstance(inner, FrameTask) or inner.mask[3:].any() or not inner.mask[:3].all():
            raise InputError(f"{owner}: task {i} ({getattr(t, 'name', type(t).__name__)}) must be a FrameTask with mask='position'")
        frames.append(inner.frame)
    if not frames:
        raise InputError(f"{owner}: no driven tasks")
    return frames


def driven_levels(levels: Sequence[Sequence[object]], tasks: Sequence[object]) -> tuple[int, ...]:
    """Indices of the levels that hold a driven task."""
    ids = {id(t) for t in tasks}
    return tuple(k for k, level in enumerate(levels) if any(id(t) in ids for t in level))


class KinematicLoop:
    """Close a task-space policy on a kinematically integrated robot through the strict IK.

    Every ``dt`` at ``t_k = k dt`` the loop measures the driven frames' positions at
    ``q_k`` (their velocity is the one commanded at the last step: a kinematic plant moves
    as asked), asks the policy for a reference when the last one has expired, sets each
    driven task's target to the reference position at ``t_{k+1}``, and lets the IK move
    ``q_k -> q_{k+1}`` over ``dt`` (its hierarchy decides what the rest of the body does).

    Args:
        ik: the IK (its levels hold the driven tasks and everything else: feet, balance, posture).
        tasks: the driven :class:`~occtrl.ik.FrameTask` (mask ``"position"``), in the order
            of the policy's task space (3 rows each).
        dt: IK step, seconds.
    """

    def __init__(self, ik: IK, tasks: Sequence[FrameTask], dt: float) -> None:
        if not isinstance(ik, IK):
            raise InputError(f"KinematicLoop: expected an occtrl.ik.IK, got {type(ik).__name__}")
        if not (np.isfinite(dt) and dt > 0):
            raise InputError(f"KinematicLoop: dt must be a positive number of seconds, got {dt!r}")
        held = {id(t) for level in ik.levels for t in level}
        self.frames = position_frames(tasks, "KinematicLoop")
        for t in tasks:
            if id(t) not in held:
                raise InputError(f"KinematicLoop: {t.name} is not in the IK's levels")
        self.ik, self.tasks, self.dt = ik, list(tasks), float(dt)
        self.points = FramePoints(ik.robot, self.frames)
        self.driven_levels = driven_levels(ik.levels, self.tasks)

    def run(self, q0: np.ndarray, policy: TaskPolicy, steps: int,
            disturbances: Mapping[int, Callable[[np.ndarray], np.ndarray]] | None = None, progress: bool = False) -> LoopRun:  # fmt: skip
        """``steps`` IK steps from ``q0`` (not modified).

        Args:
            q0: initial configuration (nq,).
            policy: ``reference = policy(t, x)`` (:class:`TaskPolicy`).
            steps: number of steps (>= 1).
            disturbances: ``{k: f}``: before step k the configuration becomes ``f(q)`` (a
                kinematic push).
            progress: print progress on stderr.

        Returns:
            a :class:`LoopRun` of ``steps + 1`` rows (row 0 the start).
        """
        if int(steps) != steps or steps < 1:
            raise InputError(f"KinematicLoop.run: steps must be a positive integer, got {steps!r}")
        disturbances = dict(disturbances or {})
        q = np.array(q0, dtype=float)
        d, nq = self.points.dim, self.ik.robot.nq
        if q.shape != (nq,):
            raise InputError(f"KinematicLoop.run: q0 must have shape ({nq},), got {q.shape}")
        Q, P = np.empty((steps + 1, nq)), np.empty((steps + 1, d))
        V, R, RV = np.zeros((steps + 1, d)), np.empty((steps + 1, d)), np.empty((steps + 1, d))
        times, relaxed, status = np.full(steps + 1, np.nan), np.zeros(steps + 1, dtype=bool), []
        velocity = np.zeros(d)
        ref: TaskReference | None = None
        for k in Progress(range(steps), "kinematic loop", enabled=progress):
            t = k * self.dt
            if k in disturbances:
                q = np.array(disturbances[k](q), dtype=float)
            p = self.points.measure(q)[0]
            Q[k], P[k], V[k] = q, p, velocity
            if ref is None or t >= ref.t1 - 1e-9:
                ref = policy(t, np.concatenate([p, velocity]))
            if k == 0:
                R[0], RV[0] = ref.at(0.0)[:2]
            target, velocity, _ = ref.at(t + self.dt)
            for i, task in enumerate(self.tasks):
                task.set_target(target[3 * i : 3 * i + 3])
            q, info = self.ik.step(q, self.dt)
            R[k + 1], RV[k + 1] = target, velocity
            times[k], relaxed[k] = info.step_time, any(info.relaxed[j] for j in self.driven_levels)
            status.append("solved" if info.ok else "failed")
        Q[steps], P[steps], V[steps] = q, self.points.measure(q)[0], velocity
        status.append("")
        t_rows = np.arange(steps + 1) * self.dt
        return LoopRun("kinematic", tuple(self.frames), t_rows, Q, P, V, R, RV, times, relaxed, tuple(status))
