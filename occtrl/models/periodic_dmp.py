"""Periodic (rhythmic) DMP (chapter section 3.3) driven by a phase oscillator.

The phase is an angle ``phi' = 1 / tau`` with ``tau = period / (2 pi)``; the transformation
system is the spring-damper of eq. (11) around an anchor ``g`` (the cycle's centre) with a
periodic forcing term ``f(phi) = sum_k psi_k(phi) w_k`` on rescaled von Mises bumps
(:class:`~occtrl.models.basis.PeriodicRadialBasis`):

    tau^2 x'' = kp (g - x) - kv tau x' + r * f(phi),

where ``r`` rescales the amplitude per dimension. Being a stable linear system driven by a
``2 pi``-periodic input, it converges to a unique limit cycle of exactly the oscillator's
period, whatever its initial state. Rollouts use the exact discretization of
:mod:`occtrl.models.spring_damper`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import SPREAD_RANGE, as_array, check_count, check_finite, check_real
from .._validation import finite_vector as _vec
from ..data.demo import check_time_stamps
from ..exceptions import InputError
from ..reference import Reference
from ._trajectories import as_demos
from .base import Model
from .basis import PeriodicRadialBasis
from .least_squares import _check_ridge, weighted_least_squares
from .lwr import LWR
from .spring_damper import rollout as _sd_rollout


def estimate_period(t: np.ndarray, x: np.ndarray) -> float:
    """Dominant period of uniformly sampled signals x (T, D) at times t (T,), in s.

    Peak of the summed power spectrum (mean removed, zero-padded 8x), refined by a
    parabola through the three bins around the peak.

    Raises:
        InputError: non-finite values, time stamps that are not strictly increasing,
            ``len(t) != len(x)``, fewer than 4 samples, or no oscillation.
    """
    x = as_array(x, "estimate_period: x")
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2:
        raise InputError(f"estimate_period: x must be (T, D), got shape {x.shape}")
    t = check_time_stamps(t, x.shape[0], "estimate_period", min_samples=4)
    check_finite(x, "estimate_period: x")
    x = x - x.mean(axis=0)
    T = x.shape[0]
    dt = (t[-1] - t[0]) / (T - 1)
    n = 8 * T
    P = (np.abs(np.fft.rfft(x * np.hanning(T)[:, None], n=n, axis=0)) ** 2).sum(axis=1)
    P[0] = 0.0
    k = int(np.argmax(P[1:-1])) + 1
    a, b, c = np.log(P[k - 1] + 1e-300), np.log(P[k] + 1e-300), np.log(P[k + 1] + 1e-300)
    delta = 0.5 * (a - c) / (a - 2 * b + c) if (a - 2 * b + c) != 0 else 0.0
    freq = (k + delta) / (n * dt)
    if not (freq > 0 and P[k] > 0):
        raise InputError("estimate_period: no oscillation found; give the period")
    return float(1.0 / freq)


class PeriodicDMP(Model):
    """Rhythmic DMP with a phase oscillator.

    Args:
        n_basis: number K of von Mises bumps over one cycle.
        stiffness, damping: ``kp``, ``kv`` in normalized time (default 156.25 and critical
            damping ``2 sqrt(kp)``).
        overlap: value of a bump at its neighbour's centre, in (0, 1).
        regression: "lwr" (local weighted means, eq. 12 with local constants) or "global"
            (one least squares on the rescaled bumps).
        ridge: Tikhonov term (>= 0).

    Attributes (after ``fit``):
        period_: s; anchor_: cycle centre (D,); amplitude_: half peak-to-peak range (D,);
        weights: forcing parameters, flat (D * K,), dimension-major.
    """

    def __init__(self, n_basis: int = 30, stiffness: float = 156.25, damping: float | None = None,
                 overlap: float = 0.5, regression: str = "global", ridge: float = 1e-10) -> None:
        n_basis = check_count(n_basis, "n_basis", minimum=2)
        stiffness = check_real(stiffness, "stiffness", strict=True, unit="1/s^2")
        damping = 2.0 * np.sqrt(stiffness) if damping is None else check_real(damping, "damping", strict=True)
        if regression not in ("lwr", "global"):
            raise InputError(f"regression must be 'lwr' or 'global', got {regression!r}")
        self.n_basis, self.stiffness, self.damping = int(n_basis), float(stiffness), float(damping)
        self.overlap, self.regression, self.ridge = float(overlap), regression, _check_ridge(ridge)
        self.basis = PeriodicRadialBasis.cover(self.n_basis, self.overlap, normalized=True)

    def fit(self, demos: Any, period: float | None = None) -> PeriodicDMP:
        """Learn the forcing term from demos covering one or more cycles.

        Args:
            demos: Demos / Demo / (t, x) pairs / arrays, starting at phase 0.
            period: cycle duration in s (default: estimated from the first demo's spectrum).
        """
        demos = as_demos(demos)
        d0 = demos[0]
        period = estimate_period(d0.t, d0.x) if period is None else check_real(period, "period", strict=True, unit="s", maximum=SPREAD_RANGE[1])
        tau = period / (2.0 * np.pi)
        self.D_ = demos.D
        # anchor and amplitude over the whole cycles of the first demo
        n_full = int(np.floor(d0.duration / period + 1e-9))
        m = int(np.searchsorted(d0.t, d0.t[0] + n_full * period, side="left")) if n_full >= 1 else d0.T
        m = max(m, 2)
        span = d0.x[:m]
        self.anchor_ = span.mean(axis=0)
        self.amplitude_ = 0.5 * np.ptp(span, axis=0)
        if (self.amplitude_ <= 0).any():
            k = int(np.flatnonzero(self.amplitude_ <= 0)[0])
            raise InputError(f"demo 0 is constant in dimension {k}: no oscillation to learn")
        P, F = [], []
        for d in demos:
            x, dx, ddx = d.x, d.derivative(1, given=False) * tau, d.derivative(2, given=False) * tau**2
            f = (ddx - self.stiffness * (self.anchor_ - x) + self.damping * dx) / self.amplitude_
            P.append(np.mod((d.t - d.t[0]) / tau, 2.0 * np.pi))
            F.append(f)
        phi, f = np.concatenate(P), np.vstack(F)
        if self.regression == "lwr":
            lwr = LWR(degree=0, ridge=self.ridge, basis=self.basis, centered=False).fit(phi, f)
            self.F_ = lwr.coef_[:, 0, :].copy()
        else:
            self.F_ = weighted_least_squares(self.basis(phi), f, ridge=self.ridge, form="left").reshape(self.n_basis, self.D_)
        self.period_ = period
        self.x0_ = d0.x[0].copy()
        self._v0 = d0.derivative(1, given=False)[0] * tau
        self._mark_fitted()
        return self

    @property
    def weights(self) -> np.ndarray:
        """Forcing parameters (K, D) as a flat vector (D * K,), dimension-major."""
        self._check_fitted()
        return self.F_.T.ravel().copy()

    @weights.setter
    def weights(self, value: np.ndarray) -> None:
        self._check_fitted()
        w = as_array(value, "weights").ravel()
        if w.size != self.n_basis * self.D_:
            raise InputError(f"weights: expected {self.n_basis * self.D_} values, got {w.size}")
        check_finite(w, "weights")
        self.F_ = w.reshape(self.D_, self.n_basis).T.copy()

    def forcing_term(self, phi: np.ndarray) -> np.ndarray:
        """Normalized forcing ``f(phi)`` at phases (T,) in rad, shape (T, D)."""
        self._check_fitted()
        return self.basis(np.mod(as_array(phi, "phi", ndim=1), 2.0 * np.pi)) @ self.F_

    def rollout(self, T: int, duration: float | None = None, period: float | None = None,
                anchor: np.ndarray | None = None, amplitude: np.ndarray | None = None,
                start: np.ndarray | None = None, start_velocity: np.ndarray | None = None,
                phase0: float = 0.0, full: bool = False) -> np.ndarray | tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Integrate the rhythmic DMP.

        Args:
            T: number of samples (>= 2).
            duration: time span in s (default: 5 periods).
            period: cycle duration in s (default: the learned one); temporal scaling.
            anchor: new cycle centre (D,); amplitude: new half range (D,) (spatial scaling).
            start, start_velocity: initial state (default: the demo's, moved and scaled with
                the anchor and amplitude, so the rollout starts on the limit cycle).
            phase0: initial oscillator phase in rad.
            full: also return times (T,) and velocities (T, D) per s.

        Returns:
            positions (T, D), or ``(t, x, dx)``.
        """
        self._check_fitted()
        T = check_count(T, "T", minimum=2)
        period = self.period_ if period is None else check_real(period, "period", strict=True, unit="s", maximum=SPREAD_RANGE[1])
        duration = 5.0 * period if duration is None else check_real(duration, "duration", strict=True, unit="s")
        tau = period / (2.0 * np.pi)
        D = self.D_
        g = self.anchor_ if anchor is None else _vec(anchor, D, "anchor")
        r = self.amplitude_ if amplitude is None else _vec(amplitude, D, "amplitude")
        c = r / self.amplitude_
        x0 = g + c * (self.x0_ - self.anchor_) if start is None else _vec(start, D, "start")
        v0 = c * self._v0 if start_velocity is None else _vec(start_velocity, D, "start_velocity") * tau
        t = np.linspace(0.0, duration, T)
        phi = phase0 + t / tau
        u = self.stiffness * g + r * self.forcing_term(phi)
        x, v = _sd_rollout(self.stiffness, self.damping, duration / (T - 1) / tau, u, x0, v0)
        return (t, x, v / tau) if full else x

    def reference(
        self, T: int, *, dt: float | None = None, period: float | None = None, order: int = 1, precision: float = 1.0
    ) -> Reference:
        """The rollout as a Reference with constant precision.

        Args:
            T: number of steps (>= 2).
            dt: time step in s (default: 5 periods over the horizon).
            period: cycle duration in s (default: the learned one).
            order: 1 for positions, 2 adds the velocities (per s).
            precision: the constant precision, 1/units^2.
        """
        if order not in (1, 2):
            raise InputError(f"order must be 1 or 2, got {order!r}")
        T = check_count(T, "T", minimum=2)
        precision = check_real(precision, "precision", unit="1/units^2")
        duration = None if dt is None else check_real(dt, "dt", strict=True, unit="s") * (T - 1)
        t, x, v = self.rollout(T, duration, period=period, full=True)  # type: ignore[misc]
        mu = x if order == 1 else np.hstack([x, v])
        n = mu.shape[1]
        return Reference(mu, np.broadcast_to(precision * np.eye(n), (T, n, n)), dt=float(t[1] - t[0]))

    def _config(self) -> dict[str, Any]:
        return {"n_basis": self.n_basis, "stiffness": self.stiffness, "damping": self.damping,
                "overlap": self.overlap, "regression": self.regression, "ridge": self.ridge}

    def _state(self) -> dict[str, np.ndarray]:
        return {"F": self.F_, "period": np.array(self.period_), "anchor": self.anchor_, "amplitude": self.amplitude_,
                "x0": self.x0_, "v0": self._v0}

    def _set_state(self, state: dict[str, np.ndarray]) -> None:
        self.F_, self.period_ = state["F"], float(state["period"])
        self.anchor_, self.amplitude_, self.x0_, self._v0 = state["anchor"], state["amplitude"], state["x0"], state["v0"]
        self.D_ = self.F_.shape[1]

    def _size(self) -> str:
        return f"D={self.D_}, period={self.period_:.4g} s"

