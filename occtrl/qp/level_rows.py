"""The rows of one priority level of a strict hierarchy."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class LevelRows:
    """Rows of a level: equalities ``A x = b`` and inequalities ``G x <= h``, both minimised
    in least squares at the level's priority (then kept by every lower level).

    Attributes:
        A: (me, n) equality rows (task weights applied, e.g. S J).
        b: (me,) right-hand sides (e.g. -gain S e).
        G: (mi, n) inequality rows.
        h: (mi,) right-hand sides.
        damping: extra Tikhonov weight of this level on ``||x||^2_M`` (units of b^2 / x^2).
    """

    A: np.ndarray
    b: np.ndarray
    G: np.ndarray
    h: np.ndarray
    damping: float = 0.0

    @classmethod
    def empty(cls, n: int, me: int = 0, mi: int = 0) -> LevelRows:
        """Zero-filled rows of the given sizes (a buffer to write into)."""
        return cls(np.zeros((me, n)), np.zeros(me), np.zeros((mi, n)), np.zeros(mi))

    @property
    def n_eq(self) -> int:
        return self.A.shape[0]

    @property
    def n_in(self) -> int:
        return self.G.shape[0]

    def residual(self, x: np.ndarray) -> float:
        """Norm of the equality error and the inequality violation at ``x``."""
        r = self.A @ x - self.b
        s = float(r @ r)
        if self.G.shape[0]:
            v = np.maximum(self.G @ x - self.h, 0.0)
            s += float(v @ v)
        return math.sqrt(s)

    def violation(self, x: np.ndarray) -> float:
        """Largest inequality violation at ``x`` (0 when all hold)."""
        if not self.G.shape[0]:
            return 0.0
        return max(float(np.max(self.G @ x - self.h)), 0.0)
