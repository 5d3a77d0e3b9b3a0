"""What one IK step reports."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True, eq=False)
class IKInfo:
    """Report of :meth:`IK.step` (immutable: tuples and a read-only ``dq``).

    Attributes:
        residuals: per level, norm of its weighted equality error plus inequality violation
            after the step's linearised solve (units of the task errors).
        task_errors: per level, the error norm of each task *before* the step.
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
    task_errors: tuple[tuple[float, ...], ...]
    relaxed: tuple[bool, ...]
    active_bounds: tuple[int, ...]
    active_inequalities: tuple[tuple[int, ...], ...]
    solve_time: float
    step_time: float
    ok: bool
    dq: np.ndarray = field(repr=False)
    clamped: bool = False
    route: str = ""
