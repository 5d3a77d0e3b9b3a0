"""ILC-modulated DMP (chapter section 4.3, ref. [25]: Gams, Nemec, Ijspeert & Ude 2014,
"Coupling movement primitives: interaction with the environment and bimanual tasks",
IEEE T-RO 30(4)).

The DMP's transformation system (eq. 11) gets a coupling term c(t),

    tau^2 x'' = kp (g - x) - kv tau x' + a f(s) + c(t),

that is learned trial after trial by iterative learning control from the error of the
executed motion (eq. 66-68):

    c_{i+1}(t) = c_0(t) + k_f (c_i(t) - c_0(t)) + L_p e_i(t + r) + L_d (e_i(t + r) - e_i(t + r - 1)),

so the primitive itself changes (its forcing term and goal stay as demonstrated) until the
robot, pushed by an unknown but repeating force or stopped by a constraint, executes the
intended motion. The update is :class:`~occtrl.refine.ilc.ILC`'s; with a zero error the
coupling stays c_0 (zero by default) and the DMP is the demonstrated one.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..exceptions import InputError
from ..models.dmp import DMP, DMPRollout
from .ilc import ILC


class ILCDMP:
    """A fitted :class:`~occtrl.models.DMP` with a coupling term learned by ILC.

    Args:
        dmp: a fitted DMP with D dimensions.
        n_steps: samples T per trial (the rollout grid).
        gain_p: learning gain L_p (scalar or (D, D)), units of c per unit of error.
        gain_d: derivative gain L_d (PD-type, eq. 67), scalar or (D, D).
        forgetting: k_f in (0, 1] (eq. 68); below one it robustifies against
            non-repeating errors at the price of a residual error.
        shift: relative degree r in steps between the coupling and the measured error.
        **rollout: fixed arguments of :meth:`DMP.rollout` (goal, start, tau, duration, ...).

    Attributes:
        ilc: the underlying :class:`ILC`; ``ilc.errors`` holds the error norm of each trial.
    """

    def __init__(
        self,
        dmp: DMP,
        n_steps: int,
        gain_p: float | np.ndarray = 1.0,
        gain_d: float | np.ndarray = 0.0,
        forgetting: float = 1.0,
        shift: int = 1,
        **rollout: Any,
    ) -> None:
        dmp._check_fitted()
        if "coupling" in rollout or "T" in rollout or "full" in rollout:
            raise InputError("ILCDMP: T, full and coupling are set by ILCDMP, not passed as rollout arguments")
        self.dmp = dmp
        self.T = int(n_steps)
        self.rollout_args = dict(rollout)
        self.ilc = ILC(self.T, dmp.D_, gain_p=gain_p, gain_d=gain_d, forgetting=forgetting, shift=shift)

    @property
    def coupling(self) -> np.ndarray:
        """The current coupling term c_i (T, D) (a copy)."""
        return self.ilc.u.copy()

    def rollout(self) -> DMPRollout:
        """The primitive of the current trial, with its coupling term (t, x, dx, s)."""
        r = self.dmp.rollout(self.T, coupling=self.ilc.u, full=True, **self.rollout_args)
        assert isinstance(r, DMPRollout)
        return r

    def nominal(self) -> DMPRollout:
        """The primitive without coupling (the demonstrated skill)."""
        r = self.dmp.rollout(self.T, full=True, **self.rollout_args)
        assert isinstance(r, DMPRollout)
        return r

    def update(self, error: np.ndarray) -> np.ndarray:
        """Learn from one trial's error ``e_i = x_desired - x_executed`` (T, D); returns c_{i+1}."""
        return self.ilc.update(error)

    def __repr__(self) -> str:
        return f"ILCDMP(D={self.dmp.D_}, T={self.T}, trials={len(self.ilc.errors)})"
