"""What one QP solve returns."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Normalized statuses, the same for every backend.
#: ``solved``: optimal within the solver's tolerances and the primal residual checked;
#: ``inaccurate``: the solver's answer is usable but not to its tolerance (or it claimed
#: optimality and the primal check failed); ``infeasible``: primal infeasible (certificate or
#: the solver's test); ``unbounded``: dual infeasible; ``max_iter`` / ``time_limit``: stopped by
#: the iteration / time bound; ``failed``: anything else (numerical failure, bad setup).
STATUSES = ("solved", "inaccurate", "infeasible", "unbounded", "max_iter", "time_limit", "failed")


def checked_status(status: str, residual: float, size: float, feasibility_tol: float) -> str:
    """A solver's claim of ``"solved"`` / ``"inaccurate"`` checked against the primal residual
    of its x: ``"inaccurate"`` above ``feasibility_tol * (1 + size)``, ``"failed"`` above
    ``sqrt(feasibility_tol) * (1 + size)`` or when the residual is not finite (``size``:
    ``max(|x|, |A x|, |C x|)``). Other statuses pass through."""
    if status not in ("solved", "inaccurate"):
        return status
    scale = 1.0 + size
    if not math.isfinite(residual) or residual > math.sqrt(feasibility_tol) * scale:
        return "failed"  # claimed optimal (or usable), misses the rows grossly
    if status == "solved" and residual > feasibility_tol * scale:
        return "inaccurate"  # the claim of optimality fails the primal check
    return status


def frozen(a: np.ndarray) -> np.ndarray:
    """A read-only copy-free view (the result owns its arrays)."""
    a = np.asarray(a, dtype=float)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class QPResult:
    """Outcome of one QP solve (immutable: its arrays are read-only).

    Multipliers follow qpsolvers' and CasADi's convention: stationarity reads
    ``P x + q + A'y + C'z + z_box = 0``; a positive ``z`` / ``z_box`` entry means the upper
    bound of that row / variable is active, a negative one the lower bound.

    Attributes:
        x: primal solution (n,) (what the solver returned, possibly NaN when it failed).
        y: multipliers of the equality rows A (me,).
        z: multipliers of the two-sided rows C (mi,).
        z_box: multipliers of the simple bounds (n,).
        status: one of :data:`STATUSES`.
        iterations: solver iterations (active-set, ADMM or interior-point steps; -1 unknown).
        solve_time: wall time of the solve call in seconds (data update excluded).
        raw_status: the solver's own status text or code.
        primal_residual: largest violation of a row, equality or bound at ``x`` (row units).
    """

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    z_box: np.ndarray
    status: str
    iterations: int
    solve_time: float
    raw_status: str
    primal_residual: float

    @property
    def solved(self) -> bool:
        """True when ``status == "solved"``."""
        return self.status == "solved"

    @property
    def usable(self) -> bool:
        """True for ``solved`` or ``inaccurate`` with a finite x."""
        return self.status in ("solved", "inaccurate") and bool(np.all(np.isfinite(self.x)))
