"""The inverse-dynamics problem of one step, in the physical variables (v̇, f, τ)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(eq=False)
class StepData:
    """What one step's formulation is built from (buffers of the workspace, filled per step).

    Notation: nv velocity dimension, na = nv - 6 actuated joints, nc active contacts,
    nf = 6 nc contact wrench coordinates (each contact's wrench about its frame origin, in
    its LOCAL axes), S = [0 | I] (na, nv) the actuation matrix.

    Attributes:
        M: (nv, nv) joint-space inertia; h: (nv,) nonlinear effects (Pinocchio's, plus the
            joint friction when modelled): ``M v̇ + h = Sᵀτ + J_cᵀ f`` (floating-base dynamics).
        Jc: (nf, nv) LOCAL Jacobians of the active contact frames, stacked.
        ac: (nf,) ``J_c v̇ = ac``: the contacts' desired spatial accelerations minus their
            drift ``J̇_c v`` (rigid contacts).
        task_A, task_b: per level, the tasks' rows (m_k, nv) on v̇ and right-hand sides (m_k,).
        lo, hi: (nv,) bounds on v̇ (joint limits in acceleration form; ±inf where none).
        tau_max: (na,) torque limits (0 for passive joints).
    """

    M: np.ndarray
    h: np.ndarray
    Jc: np.ndarray
    ac: np.ndarray
    task_A: list[np.ndarray]
    task_b: list[np.ndarray]
    lo: np.ndarray
    hi: np.ndarray
    tau_max: np.ndarray
