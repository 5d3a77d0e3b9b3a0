"""What every balance controller of the loops shares: one inverse-dynamics step per plant
step, and a reduced record of it."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..inverse_dynamics import AccelerationTask, CentroidalMomentumTask, InverseDynamics
from ..sim import MujocoPlant
from .balance_wbc import standing_wbc


class BalanceController:
    """``tau = controller(t, x)`` for :func:`occtrl.sim.run`: the balance inverse dynamics
    (:func:`~occtrl.loops.balance_wbc.standing_wbc`) with its tasks' references as they
    stand, recording per step what the physics checks need.

    Subclasses set the references (:meth:`set_references`) before the step.

    Args:
        plant: the plant.
        com_stiffness: the CoM task's stiffness, 1/s^2 (critically damped).
        momentum_damping: None (torso orientation at the top level) or the centroidal
            angular momentum task's rate, 1/s.

    Attributes:
        wbc: the :class:`~occtrl.inverse_dynamics.InverseDynamics`.
        com: its CoM task. momentum: its momentum task (None without one).
        torque_ratio: largest ``|tau| / effort`` over the actuated joints so far.
        min_normal_force: smallest sole normal force the inverse dynamics planned, N.
    """

    def __init__(self, plant: MujocoPlant, com_stiffness: float, momentum_damping: float | None = None) -> None:
        self.plant = plant
        self.wbc: InverseDynamics
        self.com: AccelerationTask
        self.momentum: CentroidalMomentumTask | None
        self.wbc, self.com, self.momentum = standing_wbc(plant, com_stiffness, momentum_damping)
        self.torque_ratio = 0.0
        self.min_normal_force = np.inf
        self.wbc_time = 0.0
        self.steps = 0
        self.relaxed_steps = 0  # steps whose top level could not hold
        self.hard_relaxed_steps = 0
        self.failed_steps = 0

    def set_references(self, t: float, x: np.ndarray) -> None:
        """Set the tasks' references for the step at ``t`` (s) from ``x = [q, v]``: none
        here (the CoM task holds the standing CoM, the momentum task zero)."""

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        self.set_references(t, x)
        tau = self.wbc(t, x)
        info = self.wbc.info
        lim = self.wbc.effort_limit
        on = lim > 0
        self.torque_ratio = max(self.torque_ratio, float(np.max(np.abs(info.tau[on]) / lim[on])))
        if info.local_wrenches.size:
            self.min_normal_force = min(self.min_normal_force, float(info.local_wrenches[:, 2].min()))
        self.wbc_time += info.step_time
        self.steps += 1
        self.relaxed_steps += bool(info.relaxed[0])
        self.hard_relaxed_steps += bool(info.hard_relaxed)
        self.failed_steps += info.status == "failed"
        return tau

    def report(self) -> dict[str, Any]:
        """The record: ``torque_ratio_max``, ``wbc_min_normal_force_N``, ``wbc_step_ms_mean``,
        ``top_level_relaxed_steps``, ``hard_relaxed_steps``, ``wbc_failed_steps``."""
        return {"torque_ratio_max": self.torque_ratio, "wbc_min_normal_force_N": self.min_normal_force,
                "wbc_step_ms_mean": 1e3 * self.wbc_time / max(self.steps, 1), "top_level_relaxed_steps": self.relaxed_steps,
                "hard_relaxed_steps": self.hard_relaxed_steps, "wbc_failed_steps": self.failed_steps}  # fmt: skip
