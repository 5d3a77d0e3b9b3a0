"""Metrics of tracking runs: tracking error, push response, recovery, limits, drift.

Every metric is a plain function of recorded arrays (a :class:`LoopRun` or its pieces),
so a problem's ``metrics.json`` can be recomputed from its ``trajectory.npz``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..exceptions import InputError
from ..robots.robot import Robot
from .loop_run import LoopRun


def rms(values: np.ndarray) -> float:
    """Root mean square of ``values`` (any shape; NaN for none)."""
    values = np.asarray(values, float)
    return float(np.sqrt(np.mean(values**2))) if values.size else float("nan")


def tracking_rms(run: LoopRun, start: float = 0.0, stop: float = np.inf) -> float:
    """RMS over rows with ``start <= t < stop`` of the per-row error norm
    ``|positions - reference|`` (all frames stacked), metres."""
    rows = run.window(start, stop)
    return rms(np.linalg.norm(run.positions[rows] - run.reference[rows], axis=1))


@dataclass(frozen=True)
class PushResponse:
    """How a pushed run left and rejoined the unpushed one, seen at one frame.

    Attributes:
        direction: the push direction (3,), unit.
        peak: largest deviation along ``direction``, metres (``δ·d``, ``δ`` the position
            of the pushed run minus that of the unpushed run at the same time).
        peak_time: seconds from the push start to the peak.
        peak_norm: largest ``|δ|``, metres.
        return_time: seconds from the push start until ``|δ|`` stays below
            ``fraction * peak_norm`` to the end of the window (NaN if it never does).
        final: ``|δ|`` at the end of the window, metres.
        fraction: the return threshold as a fraction of ``peak_norm``.
    """

    direction: np.ndarray
    peak: float
    peak_time: float
    peak_norm: float
    return_time: float
    final: float
    fraction: float


def push_response(pushed: LoopRun, nominal: LoopRun, direction: np.ndarray, push_start: float, frame: int = 0,
                  fraction: float = 0.1) -> PushResponse:  # fmt: skip
    """Compare a pushed run with the unpushed one over the pushed run's rows from ``push_start``.

    Args:
        pushed, nominal: runs of the same loop, recorded at the same times (the pushed run
            may cover only a window of the nominal one).
        direction: (3,) push direction (normalized here).
        push_start: plant time of the push, seconds.
        frame: which driven frame (index into ``frames``).
        fraction: return threshold as a fraction of the peak deviation (0 < f < 1).

    Raises:
        InputError: runs whose rows do not line up in time, a zero direction.
    """
    d = np.asarray(direction, float).reshape(3)
    if not np.linalg.norm(d) > 0 or not 0 < fraction < 1:
        raise InputError(f"push_response: need a non-zero direction and 0 < fraction < 1, got {direction!r}, {fraction!r}")
    d = d / np.linalg.norm(d)
    rows = pushed.window(push_start)
    j = np.searchsorted(nominal.t, pushed.t[rows] - 1e-9)
    if rows.size == 0 or j.max() >= len(nominal.t) or np.abs(nominal.t[j] - pushed.t[rows]).max() > 1e-9:
        raise InputError("push_response: the pushed run's rows after the push have no match in time in the nominal run")
    sl = slice(3 * frame, 3 * frame + 3)
    delta = pushed.positions[rows, sl] - nominal.positions[j, sl]
    along, norm = delta @ d, np.linalg.norm(delta, axis=1)
    t = pushed.t[rows] - push_start
    k = int(np.argmax(along))
    above = np.flatnonzero(norm > fraction * norm.max())
    back = above[-1] + 1 if above.size else 0
    ret = float(t[back]) if back < len(t) else float("nan")
    return PushResponse(d, float(along[k]), float(t[k]), float(norm.max()), ret, float(norm[-1]), float(fraction))


def recovery_time(errors: np.ndarray, t: np.ndarray, event: float, level: float) -> float:
    """Seconds from ``event`` to the first row after it whose error is below ``level``
    (``inf`` when none is)."""
    after = np.flatnonzero((t > event + 1e-9) & (np.asarray(errors) < level))
    return float(t[after[0]] - event) if after.size else float("inf")


def joint_limit_margins(robot: Robot, q: np.ndarray, start: np.ndarray | None = None) -> tuple[float, float]:
    """Smallest distance to a joint position limit over configurations (N, nq), radians,
    leaving out joints that sit at a limit in ``start`` (default ``q[0]``; e.g. grippers),
    and the largest violation (>= 0)."""
    q = np.atleast_2d(np.asarray(q, float))
    lo, hi = robot.lower[7:], robot.upper[7:]
    gap = np.minimum(q[:, 7:] - lo, hi - q[:, 7:])
    q_start = q[0] if start is None else np.asarray(start, float)
    free = np.minimum(q_start[7:] - lo, hi - q_start[7:]) > 1e-9
    return float(gap[:, free].min()), float(max(0.0, -gap.min()))


def frame_drift(robot: Robot, q0: np.ndarray, q1: np.ndarray, frames: Sequence[str]) -> float:
    """Largest pose change ``max |log6(M(q0)⁻¹ M(q1))|`` over ``frames`` (m and rad mixed:
    the largest component)."""
    return max(float(np.abs(pin.log6(robot.frame_placement(q0, f).inverse() * robot.frame_placement(q1, f)).vector).max()) for f in frames)
