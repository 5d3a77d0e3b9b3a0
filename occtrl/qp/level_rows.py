"""The rows of one priority level of a strict hierarchy."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

_versions = itertools.count(1)


def new_version() -> int:
    """A stamp never handed out before (for :attr:`LevelRows.A_version`)."""
    return next(_versions)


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
        A_version: optional stamp that a writer changes whenever it changes A (a fresh value
            from :func:`new_version`); solvers then skip recomputing what depends on A alone
            (None: they compare A itself).
    """

    A: np.ndarray
    b: np.ndarray
    G: np.ndarray
    h: np.ndarray
    damping: float = 0.0
    A_version: int | None = None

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


@dataclass(eq=False)
class StackedRows:
    """The rows of a hierarchy's levels as views of one equality block ``A, b`` and one
    inequality block ``G, h`` in level order, so that "every level above k" is one slice
    (no copy) and every level's residual one product.

    Attributes:
        A, b: (sum me, n), (sum me,) equality rows of all levels.
        G, h: (sum mi, n), (sum mi,) inequality rows of all levels.
        eq, ineq: (L + 1,) row offsets of each level in A and G.
        levels: the levels (:class:`LevelRows` whose arrays are the views).
    """

    A: np.ndarray
    b: np.ndarray
    G: np.ndarray
    h: np.ndarray
    eq: list[int]
    ineq: list[int]
    levels: list[LevelRows]

    @classmethod
    def allocate(cls, n: int, sizes: list[tuple[int, int]]) -> StackedRows:
        """Zero blocks for levels of ``(me, mi)`` rows, and their views."""
        eq, ineq = [0], [0]
        for me, mi in sizes:
            eq.append(eq[-1] + me)
            ineq.append(ineq[-1] + mi)
        A, b, G, h = np.zeros((eq[-1], n)), np.zeros(eq[-1]), np.zeros((ineq[-1], n)), np.zeros(ineq[-1])
        levels = [LevelRows(A[eq[k] : eq[k + 1]], b[eq[k] : eq[k + 1]], G[ineq[k] : ineq[k + 1]], h[ineq[k] : ineq[k + 1]])
                  for k in range(len(sizes))]  # fmt: skip
        return cls(A, b, G, h, eq, ineq, levels)

    @property
    def sizes(self) -> list[tuple[int, int]]:
        return [(self.eq[k + 1] - self.eq[k], self.ineq[k + 1] - self.ineq[k]) for k in range(len(self.levels))]

    def owns(self, levels) -> bool:
        """True when ``levels`` are exactly these views, in order."""
        if levels is self.levels:
            return True
        return len(levels) == len(self.levels) and all(a is b for a, b in zip(levels, self.levels))

    def _segments(self) -> tuple:
        """Per block (equalities, inequalities): the levels with rows and their first rows
        (for ``np.add.reduceat``, which needs non-empty segments)."""
        seg = self.__dict__.get("_seg")
        if seg is None:
            L = len(self.levels)
            eq = [k for k in range(L) if self.eq[k + 1] > self.eq[k]]
            ineq = [k for k in range(L) if self.ineq[k + 1] > self.ineq[k]]
            seg = self._seg = (eq, np.array([self.eq[k] for k in eq], dtype=np.intp), len(eq) == L,
                               ineq, np.array([self.ineq[k] for k in ineq], dtype=np.intp))  # fmt: skip
        return seg

    def residuals(self, x: np.ndarray) -> tuple[list[float], np.ndarray]:
        """Per level, :meth:`LevelRows.residual` at x, and the inequality violations (sum mi,):
        one product per block, each level's sum of squares over its own rows."""
        eq, eq_starts, every, ineq, ineq_starts = self._segments()
        r = self.A @ x
        r -= self.b
        r *= r
        if every:
            s = np.add.reduceat(r, eq_starts) if r.size else np.zeros(len(self.levels))
        else:
            s = np.zeros(len(self.levels))
            if eq:
                s[eq] = np.add.reduceat(r, eq_starts)
        if self.G.shape[0]:
            v = np.maximum(self.G @ x - self.h, 0.0)
            s[ineq] += np.add.reduceat(v * v, ineq_starts)
        else:
            v = self.h
        return np.sqrt(s, out=s).tolist(), v
