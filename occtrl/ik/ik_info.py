"""What one IK step reports."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True, eq=False)
class StepRecord:
    """What a step keeps for the reports computed on first request (copies: the IK's
    buffers change at the next step).

    Attributes:
        b, h: the stacked equality and inequality right-hand sides of the levels (before the
            level-0 remainder anticipation), read-only.
        layout: per task, level by level, ``(level, equality, start, stop)``: its rows in
            ``b`` or ``h``.
        gains: per task, in the same order, its gain at the step.
        lower, upper: the bounds on dq of the step, read-only.
        n_levels: the number of levels.
    """

    b: np.ndarray
    h: np.ndarray
    layout: tuple[tuple[int, bool, int, int], ...]
    gains: tuple[float, ...]
    lower: np.ndarray
    upper: np.ndarray
    n_levels: int


@dataclass(frozen=True, eq=False)
class IKInfo:
    """Report of :meth:`IK.step` (immutable: tuples and read-only arrays; ``task_errors`` and
    ``active_bounds`` are computed on first access from the step's record).

    Attributes:
        residuals: per level, norm of its weighted equality error plus inequality violation
            after the step's linearised solve (units of the task errors).
        task_errors: per level, the error norm of each task *before* the step (the weighted
            error ``||S e||`` of an equality task, the worst violation of an inequality task).
        relaxed: per level, True when its constraints could not all hold and were relaxed
            in least squares.
        active_bounds: tangent indices whose joint bound (position or velocity) is active.
        active_inequalities: per level, indices of inequality rows at their bound.
        solve_time: seconds spent in the solver (kinematics and row assembly excluded).
        step_time: seconds for the whole step.
        ok: False when a solver reported failure (the step then falls back to what the
            higher levels achieved, never NaN).
        dq: the tangent displacement v dt (nv,) applied.
        clamped: True when the input configuration was outside the limits and was clamped.
        route: what answered: ``"pinned"``, ``"cascade"``, ``"closed_form"``,
            ``"daqp_hierarchical"`` (strict), ``"weighted"`` or ``"nullspace"``.
    """

    residuals: tuple[float, ...]
    relaxed: tuple[bool, ...]
    active_inequalities: tuple[tuple[int, ...], ...]
    solve_time: float
    step_time: float
    ok: bool
    dq: np.ndarray = field(repr=False)
    clamped: bool = False
    route: str = ""
    record: StepRecord | None = field(default=None, repr=False)

    @functools.cached_property
    def task_errors(self) -> tuple[tuple[float, ...], ...]:
        rec = self.record
        out: list[list[float]] = [[] for _ in range(rec.n_levels)]
        for (level, equality, a, c), gain in zip(rec.layout, rec.gains):
            if equality:
                v = rec.b[a:c]
                out[level].append(math.sqrt(float(v @ v)) / gain)
            else:  # worst violation of G dq <= h at dq = 0
                out[level].append(max(0.0, -float(rec.h[a:c].min(initial=0.0))) / gain)
        return tuple(tuple(e) for e in out)

    @functools.cached_property
    def active_bounds(self) -> tuple[int, ...]:
        rec, dq, tol = self.record, self.dq, 1e-9
        return tuple(((dq <= rec.lower + tol) | (dq >= rec.upper - tol)).nonzero()[0].tolist())
