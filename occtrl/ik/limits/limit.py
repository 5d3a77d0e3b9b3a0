"""Abstract base of hard limits: box bounds on the tangent displacement dq (nv,)."""

from __future__ import annotations

import abc

import numpy as np

from ..robot_state import RobotState


class Limit(abc.ABC):
    """A limit gives bounds ``lower <= dq <= upper`` (nv,), hard at every level of the IK."""

    @abc.abstractmethod
    def compute_bounds(self, state: RobotState, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Bounds (nv,), (nv,) on dq = v dt at ``state.q`` for a step of ``dt`` seconds
        (``-inf`` / ``inf`` where unbounded). Zero must lie inside them."""

    def write_bounds(self, state: RobotState, dt: float, lower: np.ndarray, upper: np.ndarray) -> None:
        """Intersect ``lower, upper`` (nv,) in place with this limit's bounds (the IK's hot
        path; subclasses write without temporaries)."""
        a, b = self.compute_bounds(state, dt)
        np.maximum(lower, a, out=lower)
        np.minimum(upper, b, out=upper)

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"
