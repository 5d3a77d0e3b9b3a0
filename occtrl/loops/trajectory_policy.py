"""A sampled task-space path tracked with fixed gains (an approach, a planned path)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import finite_array
from ..exceptions import InputError
from .task_reference import TaskReference


class TrajectoryPolicy:
    """Follow positions sampled every ``dt`` with a fixed impedance.

    Sample ``j`` is the position at ``t = j dt``. Over ``[j dt, (j + 1) dt)`` the reference
    is the quadratic through sample ``j`` with the central-difference velocity that
    reaches sample ``j + 1`` at the interval's end (so a kinematic loop stepping at ``dt``
    gets exactly the samples as targets); after the last sample it holds it at rest.

    Args:
        positions: (T, d), task units (m), T >= 1.
        dt: seconds between samples.
        stiffness: K_p, 1/s²: scalar, (d,) or (d, d).
        damping: K_d, 1/s; default critical damping of a scalar or diagonal stiffness.

    Call it as ``reference = policy(t, x)`` (x not used: the path is open loop).
    """

    def __init__(self, positions: Any, dt: float, stiffness: Any = 100.0, damping: Any = None) -> None:
        P = finite_array(positions, "TrajectoryPolicy positions")
        if P.ndim != 2 or P.shape[0] < 1:
            raise InputError(f"TrajectoryPolicy positions: expected (T, d) with T >= 1, got shape {P.shape}")
        if not (np.isfinite(dt) and dt > 0):
            raise InputError(f"TrajectoryPolicy dt: expected a positive number of seconds, got {dt!r}")
        self.positions, self.dt = P, float(dt)
        d = P.shape[1]
        K = np.asarray(finite_array(stiffness, "TrajectoryPolicy stiffness"))
        if damping is None:
            if K.ndim == 2 and np.count_nonzero(K - np.diag(np.diag(K))):
                raise InputError("TrajectoryPolicy: a full stiffness needs an explicit damping")
            if (np.diag(K) if K.ndim == 2 else K).min() < 0:
                raise InputError("TrajectoryPolicy: stiffness must be >= 0")
            damping = 2.0 * np.sqrt(np.diag(K) if K.ndim == 2 else K)
        probe = TaskReference(0.0, 1.0, np.zeros(d), stiffness=K, damping=damping)  # checks the shapes once
        self.stiffness, self.damping = probe.stiffness, probe.damping
        nxt = np.vstack([P[1:], P[-1:]])
        prev = np.vstack([P[:1], P[:-1]])
        self._v = (nxt - prev) / (2.0 * self.dt)
        self._a = 2.0 * (nxt - P - self._v * self.dt) / self.dt**2

    @classmethod
    def min_jerk(cls, start: Any, goal: Any, duration: float, dt: float, **gains: Any) -> TrajectoryPolicy:
        """Minimum-jerk path from ``start`` to ``goal`` (d,) over ``duration`` seconds
        (``s = 10 τ³ - 15 τ⁴ + 6 τ⁵``), sampled every ``dt``."""
        a, b = finite_array(start, "min_jerk start").reshape(-1), finite_array(goal, "min_jerk goal").reshape(-1)
        if a.shape != b.shape:
            raise InputError(f"min_jerk: start and goal shapes differ, {a.shape} and {b.shape}")
        n = max(2, int(round(duration / dt)) + 1)
        s = np.linspace(0.0, 1.0, n)
        s = s**3 * (10 - 15 * s + 6 * s**2)
        return cls(a + (b - a) * s[:, None], dt, **gains)

    @property
    def duration(self) -> float:
        """Seconds until the last sample."""
        return (len(self.positions) - 1) * self.dt

    def __call__(self, t: float, x: np.ndarray | None = None) -> TaskReference:
        if not np.isfinite(t) or t < -1e-9:
            raise InputError(f"TrajectoryPolicy: time must be >= 0 s, got {t!r}")
        last = len(self.positions) - 1
        j = min(max(int(np.floor(t / self.dt + 1e-9)), 0), last)
        if j == last:
            return TaskReference(j * self.dt, np.inf, self.positions[-1], None, None, self.stiffness, self.damping)
        return TaskReference(j * self.dt, (j + 1) * self.dt, self.positions[j], self._v[j], self._a[j], self.stiffness, self.damping)
