"""What one balance MPC step returns: the planned centre of pressure and centre of mass."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .lipm import LIPM


@dataclass(frozen=True, eq=False)
class BalancePlan:
    """One step of :class:`~occtrl.control.balance_mpc.BalanceMPC` (immutable, arrays read-only).

    Attributes:
        t: time of the measurement the plan starts from, s.
        x: measured LIPM state (4,) ``[c_x, c_y, c'_x, c'_y]`` (m, m/s).
        cop: planned centre of pressure (N, 2), m, held over each interval of ``dt``.
        states: planned LIPM states (N + 1, 4), ``states[0] = x``.
        dt: interval of the plan, s.
        capture_point: ``xi = c + c'/omega`` of ``x`` (2,), m.
        status: status of the capture-constrained QP (``"solved"``, ``"infeasible"``:
            the state is not capturable without a step, ``"max_iter"``, ...), as
            :data:`~occtrl.qp.STATUSES`.
        fallback: ``""`` when that QP's plan is used; ``"relaxed"`` when the plan comes
            from the QP without the capture constraint (CoP still in the polygon);
            ``"projection"`` when no QP answered and the CoP is the capture point projected
            onto the polygon, held over the horizon.
        iterations: QP iterations of the step (both QPs when the relaxed one ran).
        qp_time: seconds in the QP solver(s); solve_time: seconds of the whole step.
        model: the LIPM the plan was made with.
    """

    t: float
    x: np.ndarray
    cop: np.ndarray
    states: np.ndarray
    dt: float
    capture_point: np.ndarray
    status: str
    fallback: str
    iterations: int
    qp_time: float
    solve_time: float
    model: LIPM

    def __post_init__(self) -> None:
        for a in (self.x, self.cop, self.states, self.capture_point):
            a.setflags(write=False)

    @property
    def capturable(self) -> bool:
        """False when the capture-constrained QP was infeasible: the measured capture point
        is outside the (shrunk) support polygon."""
        return self.status != "infeasible"

    @property
    def ok(self) -> bool:
        """True when the capture-constrained QP was solved and its plan is used."""
        return self.status in ("solved", "inaccurate") and not self.fallback

    @property
    def horizon(self) -> float:
        """Length of the plan, s."""
        return self.dt * len(self.cop)

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """CoM position, velocity and acceleration (each (2,)) the plan predicts at time
        ``t`` (s, absolute): the exact LIPM flow within the interval holding ``t``
        (clipped to the plan's span)."""
        tau = min(max(float(t) - self.t, 0.0), self.horizon)
        k = min(int(tau / self.dt), len(self.cop) - 1)
        return self.model.flow(self.states[k], self.cop[k], tau - k * self.dt)
