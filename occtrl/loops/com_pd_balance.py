"""The balance baseline: the whole-body inverse dynamics with a fixed-gain CoM PD."""

from __future__ import annotations

from ..sim import MujocoPlant
from .balance_controller import BalanceController


class ComPDBalance(BalanceController):
    """The CoM task at the standing CoM with fixed gains, ``c'' = K_p (c0 - c) - K_d c'``
    (``K_d = 2 sqrt(K_p)``), and the momentum task (when the inverse dynamics has one) at
    zero, ``L' = -K_L L``: no plan, no model. ``tau = controller(t, x)``.

    Args:
        plant: the plant.
        com_stiffness: K_p, 1/s^2.
        momentum_damping: None (torso orientation at the top level) or K_L, 1/s
            (:func:`~occtrl.loops.balance_wbc.standing_wbc`).
    """

    def __init__(self, plant: MujocoPlant, com_stiffness: float, momentum_damping: float | None = None) -> None:
        super().__init__(plant, com_stiffness, momentum_damping)
