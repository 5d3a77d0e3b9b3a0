"""Time-invariant policies ``xdot = f(x)`` (chapter section 3.8): the common interface.

A :class:`Policy` is an autonomous dynamical system fitted on demonstrations that all end
at one attractor ``x*``. Every method of this subpackage (GMR-DS, SEDS, CLF-DM, the
diffeomorphic DS) implements :meth:`Policy._velocity`; the base class validates inputs,
integrates many starts at once and stops when they have all converged.
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validation import as_array, check_count, check_finite, check_real
from ..exceptions import InputError, SolverError
from ..models.base import Model
from ._norms import norms


def ode_step(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, dt: float, method: str) -> np.ndarray:
    """One explicit Euler or classical RK4 step of ``xdot = f(x)`` for states (N, D)."""
    if method == "euler":
        return x + dt * f(x)
    k1 = f(x)
    k2 = f(x + 0.5 * dt * k1)
    k3 = f(x + 0.5 * dt * k2)
    k4 = f(x + dt * k3)
    return x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


@dataclass(frozen=True)
class Rollout:
    """Trajectories of a policy from N0 starts, integrated together.

    Attributes:
        t: time stamps in s, shape (S,), ``t[0] = 0``.
        x: states, shape (S, N0, D); with ``stop=True`` a start that entered the ball keeps
            its state from there on (frozen), with ``stop=False`` every start is integrated
            to the end.
        converged: with ``stop=True``: the start entered the ``tol`` ball; with ``stop=False``:
            it has settled, i.e. it is inside the ball at the end and slower than
            ``speed_tol`` there, shape (N0,).
        steps: index of the first sample inside the ball (``S - 1`` when it never did), (N0,).
        final_distance: distance to the attractor at the end in the state's unit, (N0,).
        final_speed: ``|f(x)|`` at the last state, in state units per second, (N0,).
    """

    t: np.ndarray
    x: np.ndarray
    converged: np.ndarray
    steps: np.ndarray
    final_distance: np.ndarray
    final_speed: np.ndarray

    def path(self, i: int) -> np.ndarray:
        """Trajectory of start ``i`` up to its convergence, shape (steps[i] + 1, D)."""
        return self.x[: self.steps[i] + 1, i]


class Policy(Model):
    """An autonomous dynamical system ``xdot = f(x)`` with a single attractor.

    Subclasses implement ``fit(demos)`` (which sets ``self.attractor`` and calls
    ``_mark_fitted``), ``_velocity(x)`` and, when the method has a Lyapunov function,
    ``_energy(x)`` with ``has_energy = True``.
    """

    has_energy: bool = False
    attractor: np.ndarray

    @abstractmethod
    def _velocity(self, x: np.ndarray) -> np.ndarray:
        """``f(x)`` for validated finite states (N, D) -> (N, D)."""

    def _energy(self, x: np.ndarray) -> np.ndarray:  # pragma: no cover - overridden where defined
        raise NotImplementedError

    @property
    def D(self) -> int:
        """Dimension of the state."""
        self._check_fitted()
        return int(self.attractor.shape[0])

    def _states(self, x: Any, name: str = "x") -> tuple[np.ndarray, bool]:
        self._check_fitted()
        arr = as_array(x, name)
        single = arr.ndim == 1
        if single:
            arr = arr[None]
        if arr.ndim != 2 or arr.shape[1] != self.D or arr.shape[0] == 0:
            raise InputError(f"{name}: expected (N, {self.D}) with N >= 1 or ({self.D},), got shape {np.shape(x)}")
        check_finite(arr, name)
        return arr, single

    def f(self, x: np.ndarray) -> np.ndarray:
        """Velocity command at states ``x`` (N, D) or (D,), in state units per second."""
        arr, single = self._states(x)
        v = self._velocity(arr)
        if not np.isfinite(v).all():  # far from the data the learned field can overflow
            raise SolverError(f"f: the velocity at states up to {np.abs(arr).max():.3g} (state units) leaves the float64 range")
        return v[0] if single else v

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return self.f(x)

    def energy(self, x: np.ndarray) -> np.ndarray:
        """Lyapunov (energy) function ``V(x) >= 0``, zero only at the attractor, shape (N,).

        Raises:
            NotImplementedError: the method has no Lyapunov function (GMR-DS).
        """
        if not self.has_energy:
            raise NotImplementedError(f"{type(self).__name__} has no Lyapunov function")
        arr, single = self._states(x)
        e = self._energy(arr)
        return e[0] if single else e

    def rollout(
        self,
        x0: np.ndarray,
        dt: float,
        T: int,
        tol: float = 1.0,
        stop: bool = True,
        method: str = "euler",
        max_substeps: int = 16,
        speed_tol: float = np.inf,
    ) -> Rollout:
        """Integrate ``xdot = f(x)`` from many starts at once.

        Args:
            x0: starts, shape (N0, D) or (D,).
            dt: time step in s.
            T: maximum number of steps.
            tol: radius of the convergence ball around the attractor (state units, e.g. mm).
            stop: stop when every start is inside the ball (converged starts are frozen).
                ``stop=False`` integrates every start for T steps and counts a start as
                converged when it has settled (inside the ball at the end, slower than
                ``speed_tol``).
            speed_tol: the speed (state units per second) below which a start inside the
                ball counts as settled (``stop=False``).
            method: ``"euler"`` (explicit, as in the SEDS reference code) or ``"rk4"``.
            max_substeps: for a policy with a Lyapunov function, a step that does not
                decrease ``V`` is redone as 2, 4, ... up to ``max_substeps`` sub-steps of the
                same total duration (1 = plain fixed-step integration). Stiff corrections
                (CLF-DM near the target) otherwise zig-zag across a level set.

        Returns:
            A :class:`Rollout` with up to ``T + 1`` samples.
        """
        x, _ = self._states(x0, "x0")
        dt, T = check_real(dt, "rollout: dt (s)", strict=True), check_count(T, "rollout: T")
        if method not in ("euler", "rk4"):
            raise InputError(f"rollout: method must be 'euler' or 'rk4', got {method!r}")
        self._max_substeps = check_count(max_substeps, "rollout: max_substeps", maximum=10**4)
        tol = check_real(tol, "rollout: tol")
        if not (isinstance(speed_tol, (int, float, np.integer, np.floating)) and speed_tol > 0):
            raise InputError(f"rollout: speed_tol must be > 0, got {speed_tol!r}")
        run = self._integrate(x, dt, T, tol, stop, method)
        if not np.isfinite(run.x).all():  # the integration left float64 (the field is learned near the data)
            raise SolverError(
                f"rollout: the states left the float64 range with dt={dt:g} s from starts up to "
                f"{np.abs(x).max():.3g} (state units); use a shorter dt or starts nearer the demonstrations"
            )
        speed = norms(self._velocity(run.x[-1]), axis=1)
        converged = run.converged if stop else run.converged & (speed < speed_tol)
        return Rollout(run.t, run.x, converged, run.steps, run.final_distance, speed)

    def settle(self, x0: np.ndarray, dt: float, T: int, tol: float = 1.0, speed_tol: float = 1.0,
               method: str = "euler") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Whether rollouts from ``x0`` have settled after ``T`` fixed steps (no freezing, no
        energy sub-steps): inside the ``tol`` ball and slower than ``speed_tol`` at the end.
        The same verdict as ``rollout(..., stop=False, max_substeps=1).converged``, without
        keeping the trajectories.

        Returns:
            ``(settled (N0,), final distance (N0,), final speed (N0,))`` in state units and
            state units per second.
        """
        x, _ = self._states(x0, "x0")
        dt, T = check_real(dt, "settle: dt (s)", strict=True), check_count(T, "settle: T")
        if method not in ("euler", "rk4"):
            raise InputError(f"settle: method must be 'euler' or 'rk4', got {method!r}")
        xf = self._final_state(x, dt, T, method)
        dist = norms(xf - self.attractor, axis=1)
        speed = norms(self._velocity(xf), axis=1)
        return (dist < tol) & (speed < speed_tol), dist, speed

    def _final_state(self, x: np.ndarray, dt: float, T: int, method: str) -> np.ndarray:
        """State after T plain fixed steps (overridden where a cheaper path exists)."""
        for _ in range(T):
            x = self._plain_step(x, dt, method)
        return x

    def _step(self, x: np.ndarray, dt: float, method: str) -> np.ndarray:
        x1 = self._plain_step(x, dt, method)
        n_max = getattr(self, "_max_substeps", 1)
        if not self.has_energy or n_max <= 1:
            return x1
        e0 = self._energy(x)
        bad = (self._energy(x1) >= e0) & (e0 > 0)  # at the equilibrium itself there is nothing to decrease
        n = 2
        while bad.any() and n <= n_max:
            idx = np.flatnonzero(bad)
            y = x[idx]
            for _ in range(n):
                y = self._plain_step(y, dt / n, method)
            x1[idx] = y
            bad[idx] = self._energy(y) >= e0[idx]
            n *= 2
        return x1

    def _plain_step(self, x: np.ndarray, dt: float, method: str) -> np.ndarray:
        return ode_step(self._velocity, x, dt, method)

    def _integrate(self, x: np.ndarray, dt: float, T: int, tol: float, stop: bool, method: str) -> Rollout:
        N0 = x.shape[0]
        xs = np.empty((T + 1, N0, x.shape[1]))
        xs[0] = x
        dist = norms(x - self.attractor, axis=1)
        done = dist < tol
        steps = np.where(done, 0, T)
        s = 0
        for s in range(1, T + 1):
            active = ~done if stop else np.ones(N0, bool)
            xs[s] = xs[s - 1]
            if active.any():
                xs[s, active] = self._step(xs[s - 1, active], dt, method)
            dist = norms(xs[s] - self.attractor, axis=1)
            new = (dist < tol) & ~done
            steps[new] = s
            done |= new
            if stop and done.all():
                break
        xs = xs[: s + 1]
        steps = np.minimum(steps, s)
        final = norms(xs[-1] - self.attractor, axis=1)
        converged = done.copy() if stop else final < tol  # without stop: inside the ball at the end
        return Rollout(dt * np.arange(s + 1), xs, converged, steps, final, np.full(N0, np.nan))
