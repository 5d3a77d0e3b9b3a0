"""The linearised rows of one priority level at one step."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class LevelRows:
    """Rows of a level: equalities ``A dq = b`` (weighted) and inequalities ``G dq <= h``.

    Attributes:
        A: (me, nv) equality rows, task weights applied (S J).
        b: (me,) right-hand sides (-gain S e).
        G: (mi, nv) inequality rows.
        h: (mi,) right-hand sides.
        damping: extra Tikhonov weight of this level (Levenberg-Marquardt terms of its tasks).
    """

    A: np.ndarray
    b: np.ndarray
    G: np.ndarray
    h: np.ndarray
    damping: float = 0.0

    @property
    def n_eq(self) -> int:
        return self.A.shape[0]

    @property
    def n_in(self) -> int:
        return self.G.shape[0]

    def residual(self, dq: np.ndarray) -> float:
        """Norm of the equality error and the inequality violation at ``dq``."""
        r = self.A @ dq - self.b
        v = np.maximum(self.G @ dq - self.h, 0.0)
        return float(np.sqrt(r @ r + v @ v))
