"""Task-space policies one after another (an approach, then the learned skill, then a hold)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..exceptions import InputError
from .task_policy import TaskPolicy
from .task_reference import TaskReference


class PolicySequence:
    """Run ``policies[i]`` from ``starts[i]`` (seconds) until the next start; the last one
    runs on. Each policy sees its own clock (``t - starts[i]``) and its references are
    shifted back to the loop's clock and cut at the next start, so the loop asks the next
    policy exactly at the switch.

    Args:
        phases: ``[(start, policy), ...]`` with increasing starts, the first at 0.

    Raises:
        InputError: empty, unsorted, or not starting at 0.
    """

    def __init__(self, phases: Sequence[tuple[float, TaskPolicy]]) -> None:
        if not phases:
            raise InputError("PolicySequence: no phases")
        starts = np.array([float(s) for s, _ in phases])
        if starts[0] != 0.0 or not np.all(np.diff(starts) > 0) or not np.all(np.isfinite(starts)):
            raise InputError(f"PolicySequence: starts must be finite, increasing and begin at 0, got {starts.tolist()}")
        for i, (_, p) in enumerate(phases):
            if not callable(p):
                raise InputError(f"PolicySequence: phase {i} is not callable ({type(p).__name__})")
        self.starts, self.policies = starts, [p for _, p in phases]

    def phase_at(self, t: float) -> int:
        """Index of the phase running at ``t`` (seconds)."""
        return int(np.searchsorted(self.starts, t + 1e-9, side="right") - 1)

    def __call__(self, t: float, x: np.ndarray | None = None) -> TaskReference:
        i = max(self.phase_at(t), 0)
        s = self.starts[i]
        end = self.starts[i + 1] if i + 1 < len(self.starts) else None
        return self.policies[i](t - s, x).shifted(s, end)
