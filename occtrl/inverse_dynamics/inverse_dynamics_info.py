"""What one inverse-dynamics step reports."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True, eq=False)
class InverseDynamicsInfo:
    """Report of :meth:`InverseDynamics.step` (immutable: tuples and read-only arrays).

    Attributes:
        tau: (na,) joint torques (N m), within the torque limits.
        dv: (nv,) joint accelerations v̇ of the solution (rad/s², base m/s² and rad/s²).
        wrenches: (n_contacts, 6) contact wrenches, force (N) then torque (N m) about each
            foot frame's origin, world axes (as ``MujocoPlant.sole_wrenches``); zero for an
            inactive contact.
        local_wrenches: (n_contacts, 6) the same in each foot frame's axes (the QP's).
        contacts: contact names; active: whether each was active.
        residuals: per level, the norm of its rows' error at the solution (its tasks'
            acceleration units, weighted).
        task_errors: per level, the error norm |e| of each task before the step.
        relaxed: per level, True when its rows could not all hold (least-squares answer):
            a conflict with a higher level or a hard constraint (a push too strong for the
            contact wrench cones, a task beyond the torque limits). A posture level below
            other tasks usually is (more rows than freedom left).
        hard_relaxed: hard groups that could not hold together and were minimised in least
            squares above every level (``"joint_limits"``, then ``"torque_limits"``: the
            torques are then clipped to the limits); empty normally.
        dynamics_residual: max |M v̇ + h - Sᵀτ - J_cᵀ f| (N, N m) of the answer.
        status: ``"solved"``, ``"inaccurate"`` (a QP of the hierarchy was inaccurate, or a
            lower level's QP failed and the answer keeps what the higher levels achieved:
            the hard constraints hold), ``"relaxed_hard"`` (hard_relaxed not empty) or
            ``"failed"`` (no usable answer: the previous torques were returned).
        route: ``"closed_form"``, ``"primal_cascade"`` (the relaxed top levels by QPs, the
            rest by a primal active set), ``"pinned"``, ``"cascade"`` (QPs) or ``"failed"``.
        solve_time: seconds in the hierarchy solve; step_time: seconds for the whole step.
    """

    tau: np.ndarray = field(repr=False)
    dv: np.ndarray = field(repr=False)
    wrenches: np.ndarray = field(repr=False)
    local_wrenches: np.ndarray = field(repr=False)
    contacts: tuple[str, ...]
    active: tuple[bool, ...]
    residuals: tuple[float, ...]
    task_errors: tuple[tuple[float, ...], ...]
    relaxed: tuple[bool, ...]
    hard_relaxed: tuple[str, ...]
    dynamics_residual: float
    status: str
    route: str
    solve_time: float
    step_time: float

    @property
    def ok(self) -> bool:
        """True unless the step failed (``status == "failed"``)."""
        return self.status != "failed"
