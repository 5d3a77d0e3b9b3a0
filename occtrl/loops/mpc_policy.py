"""A task-space MPC as a policy: replan from the measured task state, hand over the first move."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..control import MPC, Integrator, MPCResult
from ..exceptions import InputError
from ..reference import Reference
from .task_reference import TaskReference


class MPCPolicy:
    """Replan at every control step (``dt`` of the MPC's double integrator) from the
    measured task state and hand the whole-body layer the first planned move: from the
    measured ``x = [p, ṗ]`` under the first command ``u_0`` (the reference of
    :class:`TaskReference` over one step, which ends on the plan's ``x_1``), tracked with
    a fixed impedance between replans.

    Args:
        mpc: an :class:`~occtrl.control.MPC` on an :class:`~occtrl.control.Integrator` of order 2.
        schedule: the Reference to track, or ``[(start, Reference), ...]`` (seconds,
            increasing, first at 0): the reference changes when the task changes (an
            object moved). MPC step ``k = floor(t / dt)`` indexes the active reference.
        stiffness: K_p (1/s²) of the whole-body tracking between replans.
        damping: K_d (1/s); default critical damping of a scalar or diagonal stiffness.
        fallback: an MPC of the same system solved when ``mpc`` does not solve a step (e.g.
            the same problem with soft state bounds, for measured states outside the hard
            ones after a push); ``mpc`` should then be built with ``on_failure="previous"``.

    Attributes:
        results: every :class:`~occtrl.control.MPCResult` used, in order.
        fallbacks: how many steps the fallback solved.

    Raises:
        InputError: a system that is not a double integrator, a bad schedule.
    """

    def __init__(self, mpc: MPC, schedule: Reference | Sequence[tuple[float, Reference]], stiffness: Any = 100.0,
                 damping: Any = None, fallback: MPC | None = None) -> None:  # fmt: skip
        system = mpc.system
        if not isinstance(system, Integrator) or system.order != 2:
            raise InputError(f"MPCPolicy: the MPC must run on a double integrator (Integrator order 2), got {system!r}")
        if isinstance(schedule, Reference):
            schedule = [(0.0, schedule)]
        starts = np.array([float(s) for s, _ in schedule])
        if not len(starts) or starts[0] != 0.0 or not np.all(np.diff(starts) > 0):
            raise InputError(f"MPCPolicy: schedule starts must increase from 0, got {starts.tolist()}")
        self.mpc, self.dt, self.d = mpc, float(system.dt), system.dim
        self.starts, self.references = starts, [r for _, r in schedule]
        k = np.asarray(stiffness, float)
        self.stiffness = k
        self.damping = (2.0 * np.sqrt(np.diag(k) if k.ndim == 2 else k)) if damping is None else np.asarray(damping, float)
        if fallback is not None and fallback.system is not system and not (
            np.array_equal(fallback.system.A, system.A) and np.array_equal(fallback.system.B, system.B)
        ):
            raise InputError("MPCPolicy: the fallback MPC must run on the same system")
        self.fallback = fallback
        self.results: list[MPCResult] = []
        self.fallbacks = 0

    def reference_at(self, t: float) -> Reference:
        """The Reference scheduled at ``t`` (seconds)."""
        return self.references[int(np.searchsorted(self.starts, t + 1e-9, side="right") - 1)]

    def __call__(self, t: float, x: np.ndarray | None) -> TaskReference:
        if x is None or np.shape(x) != (2 * self.d,):
            raise InputError(f"MPCPolicy: needs the measured task state (shape ({2 * self.d},)), got {None if x is None else np.shape(x)}")
        k = int(np.floor(t / self.dt + 1e-9))
        ref = self.reference_at(t)
        res = self.mpc.solve(k, x, ref)
        if self.fallback is not None and res.status not in ("solved", "inaccurate"):
            res = self.fallback.solve(k, x, ref)
            self.fallbacks += 1
        self.results.append(res)
        d = self.d
        t1 = max((k + 1) * self.dt, t + 1e-9)
        return TaskReference(t, t1, x[:d], x[d:], res.u, self.stiffness, self.damping)
