"""The one calling convention of occtrl's controllers: ``u = controller(t, x)``.

Every controller maps the step ``t`` (int) and the measured state ``x`` (n,) to a command
``u`` (m,): :class:`~occtrl.control.lqt_solution.LQTSolution` (its feedback policy within
the horizon), :class:`~occtrl.control.lqr.LQRSolution` (``t`` ignored),
:class:`LQTController` (an LQT policy that holds its last gain past the horizon),
:class:`MPCController` (an :class:`~occtrl.control.mpc.MPC` replanning on its reference),
or any callable with that signature. A controller that runs a solver reports the last
step through ``status`` and ``iterations``; :func:`~occtrl.control.simulation.simulate`
logs them.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from ..exceptions import InputError
from ..reference import Reference
from .lqt_solution import LQTSolution
from .mpc import MPC
from .mpc_result import MPCResult


class Controller(ABC):
    """Base of stateful controllers: ``u = controller(t, x)``, ``reset()`` before a run."""

    def reset(self) -> None:  # noqa: B027 (an optional hook: most controllers keep no state)
        """Forget internal state before a run."""

    @abstractmethod
    def __call__(self, t: int, x: np.ndarray) -> np.ndarray:
        """Command (m,) for the measured state ``x`` (n,) at step ``t``."""

    @property
    def status(self) -> str:
        """Status of the last call (``"solved"`` for controllers without a solver)."""
        return "solved"

    @property
    def iterations(self) -> int:
        """Solver iterations of the last call (0 without a solver)."""
        return 0


class LQTController(Controller):
    """The LQT feedback policy ``u_t = k_t - K_t x_t`` (eq. 55) of a recursive or augmented
    :func:`~occtrl.control.lqt.lqt` solution; past its horizon the last gain is held."""

    def __init__(self, solution: LQTSolution) -> None:
        if solution.K is None:
            raise InputError("LQTController: the solution has no gains (use method='recursive' or 'augmented')")
        self.solution = solution

    def __call__(self, t: int, x: np.ndarray) -> np.ndarray:
        return self.solution(min(t, self.solution.T - 2), x)


class MPCController(Controller):
    """An :class:`~occtrl.control.mpc.MPC` replanning on ``reference`` at every call.

    Attributes:
        reference: the Reference tracked (may be replaced between calls).
        last: the :class:`~occtrl.control.mpc_result.MPCResult` of the last call (None before).
    """

    def __init__(self, mpc: MPC, reference: Reference) -> None:
        if not isinstance(mpc, MPC):
            raise InputError(f"MPCController: expected an MPC, got {type(mpc).__name__}")
        self.mpc, self.reference = mpc, reference
        self.last: MPCResult | None = None

    def reset(self) -> None:
        self.mpc.reset()
        self.last = None

    def __call__(self, t: int, x: np.ndarray) -> np.ndarray:
        self.last = self.mpc.solve(t, x, self.reference)
        return self.last.u

    @property
    def status(self) -> str:
        return "solved" if self.last is None else self.last.status

    @property
    def iterations(self) -> int:
        return 0 if self.last is None else self.last.iterations
