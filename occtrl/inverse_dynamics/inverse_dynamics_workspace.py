"""What an inverse dynamics keeps between steps: the state, per contact set the step's
buffers and formulation, the persistent QP solvers."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..qp.hierarchy import HierarchyWorkspace
from .dynamics_state import DynamicsState
from .formulation import Formulation
from .step_data import StepData

#: a contact set's step data, the closed form's formulation and the QPs'
Built = tuple[StepData, Formulation, Formulation]


@dataclass(eq=False)
class InverseDynamicsWorkspace:
    """Preallocated, typed state of one :class:`~occtrl.inverse_dynamics.InverseDynamics`.

    Attributes:
        state: kinematics and dynamics of the current (q, v) (one Pinocchio pass per step).
        qps: persistent QP solvers and buffers of the hierarchy.
        fallback_qps: those of the hierarchy with relaxed hard groups (rarely used).
        top_qps: the top levels' QPs of the primal cascade.
        steps: per set of active contacts (a tuple of bools), its StepData and formulations
            (the closed form's, the QPs'), built on first use.
        contact_poses: per contact, its pose when it was activated (None: taken at the next step).
        last_tau: the last torques returned (what a failed step returns again).
        working_set: the closed form's active rows at the last step (its next start).
        last_relaxed_above: whether a level above the last was relaxed at the last step (the
            next step then goes to the cascade directly); probe: steps since the last try
            of the routes that pin every level.
    """

    state: DynamicsState
    qps: HierarchyWorkspace
    fallback_qps: HierarchyWorkspace
    top_qps: HierarchyWorkspace
    contact_poses: list[pin.SE3 | None]
    last_tau: np.ndarray
    steps: dict[tuple[bool, ...], Built] = field(default_factory=dict)
    working_set: dict[int, int] = field(default_factory=dict)
    last_relaxed_above: bool = False
    probe: int = 0

    def step(self, active: tuple[bool, ...], build: Callable[[tuple[bool, ...]], Built]) -> Built:
        """The buffers and formulation of a contact set (``build`` makes them the first time)."""
        got = self.steps.get(active)
        if got is None:
            got = self.steps[active] = build(active)
        return got
