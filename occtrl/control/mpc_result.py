"""What one MPC step returns."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MPCResult:
    """Report of :meth:`~occtrl.control.mpc.MPC.solve` (immutable; arrays read-only).

    Attributes:
        u: the command to apply (m,): ``plan_u[0]``, or on a failure with
            ``on_failure="previous"`` the next command of the last good plan (zero without
            one), clipped to the bounds.
        plan_x: predicted states (T, n), ``plan_x[0]`` the measured state (None when the QP
            failed and no earlier plan exists).
        plan_u: planned commands (T-1, m), ``plan_u[0] = u`` (same None rule).
        status: ``"solved"``, ``"inaccurate"``, ``"infeasible"``, ``"max_iter"``,
            ``"time_limit"`` or ``"failed"``.
        solver_status: the solver's own status.
        iterations: solver iterations.
        solve_time: wall time of the whole step in seconds (data, QP, plan).
        qp_time: wall time in the QP solver alone, seconds.
        violation: largest violation of a hard constraint by the QP solution (solver
            tolerance), in the constraint's units; the returned plan is then clipped to
            ``u_min/u_max``. NaN when the QP failed.
        slack: largest slack used by a soft constraint in the plan (0 when all hold).
        t: the reference step of this solve.
    """

    u: np.ndarray
    plan_x: np.ndarray | None
    plan_u: np.ndarray | None
    status: str
    solver_status: str
    iterations: int
    solve_time: float
    qp_time: float
    violation: float = float("nan")
    slack: float = 0.0
    t: int = 0

    def __post_init__(self) -> None:
        for a in (self.u, self.plan_x, self.plan_u):
            if a is not None:
                a.setflags(write=False)

    @property
    def ok(self) -> bool:
        """True when the QP was solved (``"solved"`` or ``"inaccurate"``) and ``u`` is its plan."""
        return self.status in ("solved", "inaccurate")
