"""General linear inequalities on the state and the command of a linear system.

``lower <= G x_k + H u_k <= upper`` at every step ``k`` of a prediction window: workspace
half-spaces on positions (``G`` only), velocity limits (``G`` picking the velocities of a
multi-integrator), acceleration or jerk limits (``H`` only, or a mixed ``G``/``H`` row).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validation import as_array
from ..exceptions import InputError


def soft_weights(soft: float | tuple[float, float] | None, name: str) -> tuple[float, float] | None:
    """Normalize a slack weight specification to ``(linear, quadratic)``.

    Args:
        soft: None (hard constraint), a quadratic weight ``w2`` (the slack ``s >= 0`` costs
            ``w2 s^2``), or a pair ``(w1, w2)`` costing ``w1 s + w2 s^2``. Units: cost
            (of eq. 47) per unit of constraint violation (``w1``) or per squared unit (``w2``).
            An ``w1`` larger than the constraint's Lagrange multiplier makes the penalty exact
            (the slack stays zero whenever the hard problem is feasible).
        name: how the constraint is called in error messages.
    """
    if soft is None:
        return None
    w = np.atleast_1d(np.asarray(soft, dtype=float))
    if w.size == 1:
        w1, w2 = 0.0, float(w[0])
    elif w.size == 2:
        w1, w2 = float(w[0]), float(w[1])
    else:
        raise InputError(f"{name}: soft must be a weight or a pair (linear, quadratic), got {soft!r}")
    if not (np.isfinite(w1) and np.isfinite(w2) and w1 >= 0 and w2 > 0):
        raise InputError(f"{name}: slack weights must be finite with linear >= 0 and quadratic > 0, got {soft!r}")
    return w1, w2


def _bound(value: Any, p: int, name: str) -> np.ndarray:
    """A bound: a scalar or (p,) values (a copy)."""
    b = as_array(value, name)
    if b.ndim > 1 or b.size not in (1, p):
        raise InputError(f"{name}: expected a scalar or {p} values, got shape {b.shape}")
    return np.broadcast_to(b.reshape(-1), (p,)).copy()


@dataclass(frozen=True, eq=False)
class LinearConstraint:
    """Rows ``lower <= G x_k + H u_k <= upper`` applied at every step of the MPC window.

    With ``H`` None the rows constrain the predicted states ``x_1 .. x_{T-1}`` (the
    measured ``x_0`` cannot be changed); otherwise they hold for ``k = 0 .. T-2`` with the
    command ``u_k`` and the state ``x_k`` it is applied in (``x_0`` is the measurement).

    Args:
        G: state matrix (p, n), or None.
        H: command matrix (p, m), or None.
        upper: upper bounds (p,) (``h`` in ``G x + H u <= h``); ``+inf`` for none.
        lower: lower bounds (p,); default ``-inf``.
        soft: None for a hard constraint, else slack weights (see :func:`soft_weights`).
        name: label used in messages and metrics.
    """

    G: np.ndarray | None = None
    H: np.ndarray | None = None
    upper: np.ndarray | float | None = None
    lower: np.ndarray | float | None = None
    soft: float | tuple[float, float] | None = None
    name: str = "constraint"

    def __post_init__(self) -> None:
        if self.G is None and self.H is None:
            raise InputError(f"{self.name}: give G (state), H (command) or both")
        G = None if self.G is None else as_array(self.G, f"{self.name}.G", ndim=2)
        H = None if self.H is None else as_array(self.H, f"{self.name}.H", ndim=2)
        p = (G if G is not None else H).shape[0]
        if G is not None and H is not None and G.shape[0] != H.shape[0]:
            raise InputError(f"{self.name}: G has {G.shape[0]} rows but H has {H.shape[0]}")
        up = np.full(p, np.inf) if self.upper is None else _bound(self.upper, p, f"{self.name}.upper")
        lo = np.full(p, -np.inf) if self.lower is None else _bound(self.lower, p, f"{self.name}.lower")
        for M, label in ((G, "G"), (H, "H")):
            if M is not None and not np.isfinite(M).all():
                raise InputError(f"{self.name}.{label}: non-finite entry")
        if np.isnan(up).any() or np.isnan(lo).any():
            raise InputError(f"{self.name}: NaN bound")
        bad = np.flatnonzero((lo == np.inf) | (up == -np.inf))
        if bad.size:
            raise InputError(f"{self.name}: row {bad[0]} has lower {lo[bad[0]]}, upper {up[bad[0]]}: no value satisfies it")
        bad = np.flatnonzero(lo > up)
        if bad.size:
            raise InputError(f"{self.name}: row {bad[0]} has lower {lo[bad[0]]} > upper {up[bad[0]]}")
        object.__setattr__(self, "G", G)
        object.__setattr__(self, "H", H)
        object.__setattr__(self, "upper", up)
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "soft", soft_weights(self.soft, self.name))

    @property
    def rows(self) -> int:
        """Number of rows p."""
        return len(self.upper)

    def check(self, n: int, m: int) -> None:
        """Raise if the matrices do not fit a system with n states and m commands."""
        if self.G is not None and self.G.shape[1] != n:
            raise InputError(f"{self.name}.G: expected {n} columns (state size), got {self.G.shape[1]}")
        if self.H is not None and self.H.shape[1] != m:
            raise InputError(f"{self.name}.H: expected {m} columns (command size), got {self.H.shape[1]}")

    def violation(self, x: np.ndarray, u: np.ndarray | None = None) -> np.ndarray:
        """Amount by which each step violates the rows (>= 0), shape (K,).

        Args:
            x: states (K, n) at which the rows are evaluated.
            u: commands (K, m) (needed when ``H`` is set).
        """
        val = np.zeros((x.shape[0], self.rows))
        if self.G is not None:
            val += x @ self.G.T
        if self.H is not None:
            if u is None:
                raise InputError(f"{self.name}: commands are needed to evaluate H u")
            val += u @ self.H.T
        return np.maximum(np.maximum(val - self.upper, self.lower - val), 0.0).max(axis=1, initial=0.0)

    @classmethod
    def state_box(
        cls, n: int, dims: list[int], lower: np.ndarray | float, upper: np.ndarray | float, soft=None, name: str = "state box"
    ) -> LinearConstraint:
        """Bounds on selected state entries, e.g. the velocities ``[D..2D)`` of a
        multi-integrator: ``lower <= x[dims] <= upper``."""
        G = np.zeros((len(dims), n))
        G[np.arange(len(dims)), dims] = 1.0
        return cls(G=G, upper=upper, lower=lower, soft=soft, name=name)
