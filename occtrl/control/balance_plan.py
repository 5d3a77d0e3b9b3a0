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
        x: measured model state (n,): ``[c, c']`` (LIPM) or ``[c, c', lambda, phi]``
            (:class:`~occtrl.control.flywheel_lipm.FlywheelLIPM`), SI units.
        inputs: planned model inputs (N, m), held over each interval of ``dt``: the CoP
            (LIPM), or the CoP and the CMP-CoP offset ``delta`` (LIPM plus flywheel), m.
        states: planned model states (N + 1, n), ``states[0] = x``.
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
        model: the model the plan was made with (an LIPM or a FlywheelLIPM).
    """

    t: float
    x: np.ndarray
    inputs: np.ndarray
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
        for a in (self.x, self.inputs, self.states, self.capture_point):
            a.setflags(write=False)

    @property
    def cop(self) -> np.ndarray:
        """Planned centre of pressure (N, 2), m."""
        return self.inputs[:, :2]

    @property
    def cmp(self) -> np.ndarray:
        """Planned centroidal moment pivot (N, 2), m: the point the CoM is pushed away from
        (the CoP for the LIPM, ``p + delta`` with a flywheel)."""
        if self.inputs.shape[1] == 2:
            return self.inputs
        return self.inputs[:, :2] + self.inputs[:, 2:4]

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

    def _interval(self, t: float) -> tuple[int, float]:
        tau = min(max(float(t) - self.t, 0.0), self.horizon)
        k = min(int(tau / self.dt), len(self.inputs) - 1)
        return k, tau - k * self.dt

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """CoM position, velocity and acceleration (each (2,)) the plan predicts at time
        ``t`` (s, absolute): the model's exact flow within the interval holding ``t``
        (clipped to the plan's span)."""
        k, tau = self._interval(t)
        return self.model.flow(self.states[k], self.inputs[k], tau)

    def momentum_reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Centroidal angular momentum ``[L_x, L_y]`` (N·m·s) and its rate (N·m) the plan
        predicts at time ``t`` (s, absolute); zero for a plan of the LIPM (no flywheel)."""
        if self.inputs.shape[1] == 2:
            return np.zeros(2), np.zeros(2)
        k, tau = self._interval(t)
        lam, rate = self.states[k, 4:6] + tau * self.inputs[k, 2:4], self.inputs[k, 2:4]
        return self.model.to_momentum(lam), self.model.to_momentum(rate)
