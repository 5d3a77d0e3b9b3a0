"""Repetitive control (chapter section 4.3): ILC without resets, for periodic tasks.

The command repeats with the task's period N (steps) and is corrected, online, by the
error one period earlier: ``u(t) = k_f u(t - N) + L e(t - N + r) + L_d Δe(t - N + r)``.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import InputError
from .ilc import square_gain


class RepetitiveController:
    """Online repetitive controller with period ``period`` steps.

    Args:
        period: N, steps per period.
        n_inputs: m.
        gain: L (P-type), scalar or (m, m).
        gain_d: derivative gain on the error's step difference (PD-type), scalar or (m, m).
        forgetting: k_f in (0, 1].
        shift: relative degree r of the plant (steps).

    At every step t, call :meth:`command` for the feedforward, then :meth:`observe` with an
    error; ``shift`` says which command that error answers: ``shift = 0`` when the error is
    measured after the step is applied (caused by the command of step t), ``shift = 1``
    when it is the error at the start of step t (caused by the command of step t - 1).
    """

    def __init__(
        self,
        period: int,
        n_inputs: int,
        gain: float | np.ndarray = 1.0,
        forgetting: float = 1.0,
        shift: int = 1,
        gain_d: float | np.ndarray = 0.0,
    ) -> None:
        if int(period) != period or period < 2:
            raise InputError(f"period must be an integer >= 2, got {period}")
        if not 0.0 < forgetting <= 1.0:
            raise InputError(f"forgetting factor must be in (0, 1], got {forgetting}")
        self.N, self.m, self.kf, self.shift = int(period), int(n_inputs), float(forgetting), int(shift)
        self.L, self.Ld = square_gain(gain, self.m, "gain"), square_gain(gain_d, self.m, "gain_d")
        self._e_prev = np.zeros(self.m)
        self.memory = np.zeros((self.N, self.m))  # u over the last period, by phase
        self.t = 0

    def command(self) -> np.ndarray:
        """Feedforward command for the current step (m,)."""
        return self.memory[self.t % self.N].copy()

    def observe(self, error: np.ndarray) -> None:
        """Error (m,) of the output ``shift`` steps after the command of step ``t - shift``;
        updates that phase's command for the next period, then advances time."""
        e = np.asarray(error, dtype=float).reshape(self.m)
        if not np.all(np.isfinite(e)):
            raise InputError(f"repetitive control: non-finite error at step {self.t}")
        k = (self.t - self.shift) % self.N
        if self.t >= self.shift:
            self.memory[k] = self.kf * self.memory[k] + self.L @ e + self.Ld @ (e - self._e_prev)
        self._e_prev = e
        self.t += 1
