"""Closed-loop simulation: a plant (which may differ from the controller's model), a
controller (LQT feedback or MPC), a log, and metrics against the Reference.

The plant is a :class:`~occtrl.control.system.LinearSystem` plus composable
:class:`PlantEffect` options applied in the order given: ``MassScale`` (model error),
``Delay`` (transport delay of the command), ``ActuatorLimits`` (saturation),
``ProcessNoise``, ``MeasurementNoise``, ``Push`` (an external impulse at a given step).
Everything random draws from one ``numpy.random.Generator`` seeded by ``simulate(seed=)``,
so a run is reproducible.

Example::

    plant = Plant(sys, [Delay(1), ActuatorLimits(-1, 1), Push(step=80, dx=[0, 0, 0.5, 0])])
    log = simulate(plant, MPCController(mpc, ref), x0, steps=200, seed=0)   # any u = ctrl(t, x)
    m = metrics(log, ref, u_min=-1, u_max=1)      # tracking error, violations, solve times
    plot_closed_loop(log, ref)                    # occtrl.viz.plots
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._validation import as_array, check_count, check_real, finite_array
from ..exceptions import InputError
from ..reference import Reference
from .linear_constraint import LinearConstraint
from .system import LinearSystem

# ---------------------------------------------------------------------------- plant


class PlantEffect:
    """One way the real plant differs from the nominal model. Override any hook."""

    def reset(self, n: int, m: int) -> None:
        """Called at the start of a run with the state and command sizes."""

    def command(self, u: np.ndarray, t: int, rng: np.random.Generator) -> np.ndarray:
        """Transform the command on its way to the plant (step ``t``)."""
        return u

    def state(self, x: np.ndarray, t: int, rng: np.random.Generator) -> np.ndarray:
        """Transform the state reached at step ``t`` (after the dynamics)."""
        return x

    def measure(self, x: np.ndarray, t: int, rng: np.random.Generator) -> np.ndarray:
        """What the controller sees of the state at step ``t``."""
        return x


def _std(std: Any, who: str) -> np.ndarray:
    """A noise standard deviation: a finite scalar or (n,) vector >= 0 (state units)."""
    s = finite_array(std, f"{who}: std")
    if s.ndim > 1 or (s < 0).any():
        raise InputError(f"{who}: std must be a scalar or (n,) values >= 0, got shape {s.shape}")
    return s


class MassScale(PlantEffect):
    """The real mass (inertia) is ``factor`` times the model's: a command yields
    ``1/factor`` of the modelled acceleration (``B_true = B / factor``)."""

    def __init__(self, factor: float) -> None:
        self.factor = check_real(factor, "MassScale: factor", strict=True)

    def command(self, u, t, rng):
        return u / self.factor


class Delay(PlantEffect):
    """The command reaches the plant ``steps`` steps late (zeros before the first arrives)."""

    def __init__(self, steps: int) -> None:
        self.steps = check_count(steps, "Delay: steps", minimum=0)

    def reset(self, n, m):
        self._queue: deque[np.ndarray] = deque([np.zeros(m)] * self.steps)

    def command(self, u, t, rng):
        if self.steps == 0:
            return u
        self._queue.append(u)
        return self._queue.popleft()


class ActuatorLimits(PlantEffect):
    """Saturation of the commands at ``[lower, upper]`` (scalars or (m,))."""

    def __init__(self, lower: float | np.ndarray, upper: float | np.ndarray) -> None:
        self.lower, self.upper = as_array(lower, "ActuatorLimits: lower"), as_array(upper, "ActuatorLimits: upper")
        if np.isnan(self.lower).any() or np.isnan(self.upper).any():
            raise InputError("ActuatorLimits: NaN bound")
        if self.lower.ndim > 1 or self.upper.ndim > 1 or ((self.lower.size > 1 < self.upper.size) and self.lower.size != self.upper.size):
            raise InputError(f"ActuatorLimits: lower {self.lower.shape} and upper {self.upper.shape} must be scalars or (m,)")
        if (self.lower > self.upper).any():
            raise InputError("ActuatorLimits: lower > upper")

    def reset(self, n, m):
        for label, b in (("lower", self.lower), ("upper", self.upper)):
            if b.size not in (1, m):
                raise InputError(f"ActuatorLimits: {label} has {b.size} values for {m} commands")

    def command(self, u, t, rng):
        return np.clip(u, self.lower, self.upper)


class ProcessNoise(PlantEffect):
    """Additive Gaussian noise on the state after each step, std (scalar or (n,)) in state units."""

    def __init__(self, std: float | np.ndarray) -> None:
        self.std = _std(std, "ProcessNoise")

    def reset(self, n, m):
        if self.std.size not in (1, n):
            raise InputError(f"ProcessNoise: std has {self.std.size} values for {n} states")

    def state(self, x, t, rng):
        return x + self.std * rng.standard_normal(x.shape)


class MeasurementNoise(PlantEffect):
    """Additive Gaussian noise on what the controller measures, std (scalar or (n,))."""

    def __init__(self, std: float | np.ndarray) -> None:
        self.std = _std(std, "MeasurementNoise")

    def reset(self, n, m):
        if self.std.size not in (1, n):
            raise InputError(f"MeasurementNoise: std has {self.std.size} values for {n} states")

    def measure(self, x, t, rng):
        return x + self.std * rng.standard_normal(x.shape)


class Push(PlantEffect):
    """An external push: ``dx`` (n,) is added to the state reached at step ``step``
    (e.g. a velocity jump ``[0, 0, 0.5, 0]`` for a 2-D double integrator)."""

    def __init__(self, step: int, dx: np.ndarray) -> None:
        self.step, self.dx = check_count(step, "Push: step"), finite_array(dx, "Push.dx", ndim=1)

    def reset(self, n, m):
        if self.dx.shape != (n,):
            raise InputError(f"Push.dx: expected shape ({n},), got {self.dx.shape}")

    def state(self, x, t, rng):
        return x + self.dx if t == self.step else x


class Plant:
    """The simulated system: true dynamics and composable effects (applied in order).

    Args:
        system: true dynamics (may differ from the controller's model).
        effects: :class:`PlantEffect` instances.
    """

    def __init__(self, system: LinearSystem, effects: Sequence[PlantEffect] = ()) -> None:
        if not isinstance(system, LinearSystem):
            raise InputError(f"Plant: expected a LinearSystem, got {type(system).__name__}")
        for e in effects:
            if not isinstance(e, PlantEffect):
                raise InputError(f"Plant: effects must be PlantEffect instances, got {type(e).__name__}")
        self.system, self.effects = system, list(effects)

    def reset(self) -> None:
        for e in self.effects:
            e.reset(self.system.n, self.system.m)

    def step(self, x: np.ndarray, u: np.ndarray, t: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Apply command ``u`` at step ``t``; returns ``(x_{t+1}, u actually applied)``."""
        for e in self.effects:
            u = e.command(u, t, rng)
        x_next = self.system.At(t) @ x + self.system.Bt(t) @ u
        for e in self.effects:
            x_next = e.state(x_next, t + 1, rng)
        return x_next, u

    def measure(self, x: np.ndarray, t: int, rng: np.random.Generator) -> np.ndarray:
        for e in self.effects:
            x = e.measure(x, t, rng)
        return x

    def __repr__(self) -> str:
        return f"Plant({self.system!r}, effects={[type(e).__name__ for e in self.effects]})"


# ---------------------------------------------------------------------------- log and run


@dataclass
class SimulationLog:
    """What happened in a closed-loop run of ``S`` steps.

    Attributes:
        x: true states (S+1, n).
        y: measured states given to the controller (S, n).
        u: commands from the controller (S, m).
        u_applied: commands that entered the true dynamics after the plant effects (S, m).
        solve_time: controller wall time per step in seconds (S,).
        status: controller (solver) status per step, list of S strings.
        iterations: solver iterations per step (S,).
        dt: time step in seconds (or None).
    """

    x: np.ndarray
    y: np.ndarray
    u: np.ndarray
    u_applied: np.ndarray
    solve_time: np.ndarray
    status: list[str] = field(default_factory=list)
    iterations: np.ndarray | None = None
    dt: float | None = None

    @property
    def steps(self) -> int:
        return self.u.shape[0]

    def save(self, path: str | Path) -> None:
        """Write the arrays to ``.npz`` (no pickle)."""
        np.savez(path, x=self.x, y=self.y, u=self.u, u_applied=self.u_applied, solve_time=self.solve_time,
                 status=np.array(self.status, dtype=str), iterations=self.iterations)  # fmt: skip


def simulate(plant: Plant | LinearSystem, controller: Callable[[int, np.ndarray], np.ndarray], x0: np.ndarray, steps: int,
             seed: int | None = 0) -> SimulationLog:  # fmt: skip
    """Run the closed loop for ``steps`` steps from ``x0``.

    Args:
        plant: a :class:`Plant` (or a bare system: the exact model, no effects).
        controller: any controller ``u = controller(t, x)`` (:class:`LQTController`,
            :class:`MPCController`, an ``LQTSolution``, an ``LQRSolution``, a function);
            its ``reset()``, ``status`` and ``iterations`` are used when it has them.
        x0: initial true state (n,).
        steps: number of control steps S.
        seed: seed of the generator used by every random effect (reproducible runs).

    Returns:
        a :class:`SimulationLog`.
    """
    if isinstance(plant, LinearSystem):
        plant = Plant(plant)
    n, m = plant.system.n, plant.system.m
    x0 = finite_array(x0, "x0", ndim=1)
    if x0.shape != (n,):
        raise InputError(f"x0: expected shape ({n},), got {x0.shape}")
    steps = check_count(steps, "simulate: steps")
    if not callable(controller):
        raise InputError(f"controller: expected a callable u = controller(t, x), got {type(controller).__name__}")
    rng = np.random.default_rng(seed)
    plant.reset()
    if hasattr(controller, "reset"):
        controller.reset()
    X = np.empty((steps + 1, n))
    Y = np.empty((steps, n))
    U = np.empty((steps, m))
    Ua = np.empty((steps, m))
    times = np.empty(steps)
    its = np.zeros(steps, dtype=int)
    status: list[str] = []
    X[0] = x0
    x = x0
    for t in range(steps):
        y = plant.measure(x, t, rng)
        t0 = time.perf_counter()
        u = np.asarray(controller(t, y), float)
        times[t] = time.perf_counter() - t0
        if u.shape != (m,):
            raise InputError(f"controller returned shape {u.shape} at step {t}, expected ({m},)")
        status.append(getattr(controller, "status", "solved"))
        its[t] = getattr(controller, "iterations", 0)
        x, ua = plant.step(x, u, t, rng)
        Y[t], U[t], Ua[t], X[t + 1] = y, u, ua, x
    return SimulationLog(X, Y, U, Ua, times, status, its, plant.system.dt)


# ---------------------------------------------------------------------------- metrics


def _excess(v: np.ndarray, lo: Any, hi: Any) -> float:
    if lo is None and hi is None:
        return 0.0
    lo = -np.inf if lo is None else np.asarray(lo, float)
    hi = np.inf if hi is None else np.asarray(hi, float)
    return float(np.maximum(np.maximum(v - hi, lo - v), 0.0).max(initial=0.0))


def metrics(
    log: SimulationLog,
    reference: Reference,
    R: Any = None,
    u_min: Any = None,
    u_max: Any = None,
    x_min: Any = None,
    x_max: Any = None,
    constraints: Sequence[LinearConstraint] = (),
    dims: Sequence[int] | None = None,
) -> dict[str, float]:
    """Tracking error against the Reference, constraint violations and solve times.

    The reference step of state ``x_t`` is ``t`` (the last step is repeated past the end).

    Args:
        log: a :class:`SimulationLog`.
        reference: Reference over the state (n dimensions).
        R: control weight (scalar or (m, m)) to add the control cost to ``cost``; None: omit.
        u_min, u_max: command bounds checked on ``log.u``; x_min, x_max: state bounds on ``log.x``.
        constraints: :class:`LinearConstraint` rows checked on the logged states/commands.
        dims: state dimensions of the Euclidean errors (e.g. the positions
            ``system.position_dims()``); default: those with non-zero precision somewhere.

    Returns:
        ``tracking_rms`` (RMS over constrained steps of the precision-weighted error
        ``sqrt((x-mu)' Q (x-mu))``), ``tracking_max``, ``error_rms`` (Euclidean on ``dims``,
        over the steps with non-zero precision), ``final_error`` (Euclidean on ``dims`` at
        the last logged state), ``cost`` (eq. 47 on the
        run), ``u_violation``, ``x_violation``, ``constraint_violation`` (largest excess, 0
        when all hold), ``solve_time_median_ms``, ``solve_time_max_ms``, ``failures``
        (steps whose status was not solved).
    """
    if not isinstance(reference, Reference):
        raise InputError(f"reference: expected a Reference, got {type(reference).__name__}")
    S, n = log.steps, log.x.shape[1]
    if reference.n != n:
        raise InputError(f"reference has {reference.n} dimensions, the logged state {n}")
    idx = np.minimum(np.arange(S + 1), reference.T - 1)
    mu, Q = reference.mu[idx], reference.Q[idx]
    e = log.x - mu
    w = np.einsum("ti,tij,tj->t", e, Q, e)
    on = np.abs(Q).max(axis=(1, 2)) > 0
    if dims is None:
        dims = np.flatnonzero(np.abs(np.einsum("tii->ti", Q)).max(axis=0) > 0)
    else:
        dims = np.asarray(dims, dtype=int)
    tracked = e[on][:, dims] if on.any() else np.zeros((0, len(dims)))
    cost = float(w.sum())
    if R is not None:
        Rm = np.asarray(R, float) * np.eye(log.u.shape[1]) if np.ndim(R) == 0 else np.asarray(R, float)
        cost += float(np.einsum("ti,ij,tj->", log.u, Rm, log.u))
    last = np.flatnonzero(on)
    out = {
        "tracking_rms": float(np.sqrt(np.maximum(w[on], 0).mean())) if on.any() else 0.0,
        "tracking_max": float(np.sqrt(np.maximum(w[on], 0).max())) if on.any() else 0.0,
        "error_rms": float(np.sqrt((tracked**2).sum(axis=1).mean())) if tracked.size else 0.0,
        "final_error": float(np.linalg.norm(e[-1, dims])) if dims.size and last.size else 0.0,
        "cost": cost,
        "u_violation": _excess(log.u, u_min, u_max),
        "x_violation": _excess(log.x[1:], x_min, x_max),
        "constraint_violation": 0.0,
        "solve_time_median_ms": float(1e3 * np.median(log.solve_time)),
        "solve_time_max_ms": float(1e3 * np.max(log.solve_time)),
        "failures": int(sum(s not in ("solved", "inaccurate") for s in log.status)),
    }
    for c in constraints:
        if c.H is None:
            v = c.violation(log.x[1:])
        else:
            v = c.violation(log.x[:-1], log.u)
        out["constraint_violation"] = max(out["constraint_violation"], float(v.max(initial=0.0)))
    return out


__all__ = [
    "ActuatorLimits",
    "Delay",
    "MassScale",
    "MeasurementNoise",
    "Plant",
    "PlantEffect",
    "ProcessNoise",
    "Push",
    "SimulationLog",
    "metrics",
    "simulate",
]
