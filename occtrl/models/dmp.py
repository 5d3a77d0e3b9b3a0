"""Discrete dynamical movement primitive (chapter section 3.3, eq. 11-12).

Transformation system (eq. 11) with temporal scaling ``tau`` (the movement duration, s):

    tau^2 x'' = kp (g - x) - kv tau x' + a * f(s),       tau s' = -alpha s,

with ``f(s) = sum_k phi_k(s) s F_k`` (rescaled RBFs, eq. 8, centred at regular time
intervals) learned by LWR (eq. 12) or, in the Fig. 3 variant, by GMR on a GMM of
``[s, f]``. ``a`` handles the motion amplitude as the chapter's note suggests: the forcing
term is learned for the normalized variable ``(x - x0) / (g - x0)`` and multiplied by
``a = g - x0`` of the new start and goal (``scaling="amplitude"``, per dimension). A
rollout to a new start/goal is then the demo scaled about its start, dimension by
dimension. When ``g = x0`` in a dimension this normalization is undefined (the demo's
shape would be scaled by zero): fitting such a demo, or asking for such a rollout, raises
:class:`~occtrl.exceptions.InputError` and ``scaling="none"`` (forcing term in absolute
units, the goal only moves the attractor) is the way to learn or replay it.

The movement ends at ``t = tau``, where the phase has decayed to ``s_tau = exp(-alpha)``.
There the fitted DMP is at the goal, and its forcing term has vanished (``fit(end="goal")``,
the default: the regression is constrained so that the rollout of the fit reaches ``g`` at
``t = tau`` with ``f(s_tau) = 0``); after ``tau`` the forcing is zero and the spring-damper
alone drives the system (critically damped: it settles on ``g`` without oscillating, as the
chapter's DMP converges to its attractor point). A demo that reaches its goal still moving
(every LASA demo does, at 0-50 mm/s) is reproduced moving too; ``fit(end="rest")`` also
asks for zero velocity at ``tau``: the transformation system has then converged at the end
of the movement, at the cost of bending the demo's last part. ``end="free"`` is the plain
regression of eq. (12).

Rollouts integrate the linear transformation system exactly
(:mod:`occtrl.models.spring_damper`), vectorized over steps, dimensions and parameter
vectors; phase stopping (the phase slows down while the robot lags behind,
``tau_eff = tau (1 + gain |x_actual - x|^2)``) is the one sequential path.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Literal

import numpy as np

from .._validation import as_array, check_count, check_finite, check_real
from .._validation import finite_vector as _vec
from ..exceptions import InputError
from ..reference import Reference
from ._trajectories import as_demos
from .base import Model
from .basis import RadialBasis, widths_from_overlap
from .dmp_rollout import DMPRollout
from .least_squares import _check_ridge, weighted_least_squares
from .lwr import LWR
from .phase_stopping import phase_stop_rollout
from .spring_damper import rollout as _sd_rollout

Scaling = Literal["amplitude", "none"]
End = Literal["goal", "rest", "free"]


class DMP(Model):
    """Discrete DMP with forcing terms learned by LWR (eq. 12) or GMR (Fig. 3).

    Args:
        n_basis: number K of RBFs per dimension (LWR forcing).
        stiffness: ``kp`` in normalized time (1/tau^2 units); default 156.25 (= 25 * 6.25).
        damping: ``kv``; default ``2 sqrt(kp)`` (critical damping: no overshoot of the
            spring-damper once the forcing has vanished).
        alpha: phase decay; default ``log(100)``: the phase reaches 0.01 at ``t = tau``.
        overlap: value of an RBF at its neighbour's centre, in (0, 1).
        scaling: "amplitude" (forcing times ``g - x0``, see module docstring) or "none".
        regression: "global" (default): one least squares on the blended design
            ``phi_k(s) s`` (the fit movement-primitives uses; 3-30x lower reproduction error
            than "lwr" on LASA at 50 basis functions); "lwr": K independent local
            regressions (eq. 12, the chapter's LWR).
        ridge: Tikhonov term of the regression (units of s^2 x weight), >= 0.
        forcing: "lwr" (eq. 12) or "gmr" (Fig. 3; needs :class:`~occtrl.models.GMM`).
        n_components: GMM components of the GMR forcing.
        precision: constant precision of :meth:`reference` for the LWR forcing, in
            1/units^2 (the LWR DMP has no variance of its own).
        given_derivatives: use the velocities/accelerations stored in the demos instead of
            finite differences of the positions. Off by default: the integrator reproduces
            positions, so derivatives consistent with them fit better (LASA's stored
            derivatives are zeroed at the last sample although the hand still moves there).

    Attributes (after ``fit``):
        start_, goal_: start and goal of the (first) demo, shape (D,).
        tau_: mean demo duration, s.
        weights: forcing parameters as a flat vector (D * K,) ordered dimension-major
            (``F.T.ravel()``), get/set (for policy search).
    """

    def __init__(
        self,
        n_basis: int = 50,
        stiffness: float = 156.25,
        damping: float | None = None,
        alpha: float | None = None,
        overlap: float = 0.5,
        scaling: Scaling = "amplitude",
        regression: str = "global",
        ridge: float = 1e-10,
        forcing: str = "lwr",
        n_components: int = 10,
        precision: float = 1.0,
        given_derivatives: bool = False,
    ) -> None:
        n_basis = check_count(n_basis, "n_basis", minimum=2)
        # beyond 1e8 1/s^2 the transformation system's rate sqrt(K) exceeds any sampling rate
        stiffness = check_real(stiffness, "stiffness", strict=True, unit="1/s^2", maximum=1e8)
        damping = 2.0 * np.sqrt(stiffness) if damping is None else check_real(damping, "damping", strict=True, unit="1/s")
        alpha = float(np.log(100.0)) if alpha is None else check_real(alpha, "alpha", strict=True)
        if scaling not in ("amplitude", "none"):
            raise InputError(f"scaling must be 'amplitude' or 'none', got {scaling!r}")
        if regression not in ("lwr", "global"):
            raise InputError(f"regression must be 'lwr' or 'global', got {regression!r}")
        if forcing not in ("lwr", "gmr"):
            raise InputError(f"forcing must be 'lwr' or 'gmr', got {forcing!r}")
        self.n_basis, self.stiffness, self.damping, self.alpha = int(n_basis), float(stiffness), damping, alpha
        self.overlap, self.scaling, self.regression = float(overlap), scaling, regression
        self.ridge, self.forcing, self.n_components = _check_ridge(ridge), forcing, check_count(n_components, "n_components")
        self.precision = check_real(precision, "precision", unit="1/units^2")
        self.given_derivatives = bool(given_derivatives)
        # RBFs at regular time intervals, i.e. at s = exp(-alpha u_k) (section 3.3)
        centers = np.exp(-alpha * np.linspace(0.0, 1.0, self.n_basis))
        self.basis = RadialBasis(centers, widths_from_overlap(centers, self.overlap), normalized=True)
        self._cache: dict[tuple[int, float], tuple[np.ndarray, np.ndarray]] = {}

    # ------------------------------------------------------------------ phase and forcing
    def phase(self, t: np.ndarray, tau: float | None = None) -> np.ndarray:
        """Phase ``s(t) = exp(-alpha t / tau)`` (solution of ``tau s' = -alpha s``), shape (T,)."""
        tau = self.tau_ if tau is None else tau
        return np.exp(-self.alpha * np.asarray(t, dtype=float) / tau)

    @property
    def phase_end(self) -> float:
        """Phase at the end of the movement ``t = tau``: ``s_tau = exp(-alpha)``; the forcing
        term is zero for ``s < s_tau`` (after the movement)."""
        return float(np.exp(-self.alpha))

    def _design(self, s: np.ndarray) -> np.ndarray:
        """``Psi[t, k] = phi_k(s_t) s_t`` (eq. 11) during the movement, 0 after it, shape (T, K)."""
        P = self.basis(s)
        P *= np.where(s >= self.phase_end * (1.0 - 1e-9), s, 0.0)[:, None]
        return P

    def _rollout_design(self, T: int, h: float) -> tuple[np.ndarray, np.ndarray]:
        """Phase (T,) and design (T, K) on a rollout grid, cached: repeated rollouts (policy
        search) only pay for the filter."""
        key = (T, h)
        hit = self._cache.get(key)
        if hit is None:
            s = np.exp(-self.alpha * h * np.arange(T))
            hit = (s, self._design(s))
            hit[0].setflags(write=False)
            hit[1].setflags(write=False)
            if len(self._cache) > 16:
                self._cache.clear()
            self._cache[key] = hit
        return hit

    def forcing_term(self, s: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
        """Normalized forcing term ``f(s)``, shape (T, D) (or (B, T, D) for a batch of weights).

        Args:
            s: phase values, shape (T,).
            weights: optional flat parameters (D * K,) or (B, D * K); default the fitted ones.
        """
        self._check_fitted()
        s = as_array(s, "s", ndim=1)
        if self.forcing == "gmr" and weights is None:
            return self._gmr_forcing(s)[0]
        F = self._weights_matrix(weights)  # (B, K, D) or (K, D)
        return self._design(s) @ F

    def _weights_matrix(self, weights: np.ndarray | None) -> np.ndarray:
        if self.forcing == "gmr":
            raise InputError("a DMP with GMR forcing has no basis weights (forcing='lwr' has)")
        if weights is None:
            return self.F_
        w = as_array(weights, "weights")
        n = self.n_basis * self.D_
        if w.shape[-1] != n or w.ndim > 2:
            raise InputError(f"weights: expected shape ({n},) or (B, {n}), got {w.shape}")
        check_finite(w.reshape(-1, n), "weights")
        return np.swapaxes(w.reshape(w.shape[:-1] + (self.D_, self.n_basis)), -1, -2)

    @property
    def weights(self) -> np.ndarray:
        """Forcing parameters ``F`` (K, D) as a flat vector (D * K,), dimension-major."""
        self._check_fitted()
        return self._weights_matrix(None).T.ravel().copy()

    @weights.setter
    def weights(self, value: np.ndarray) -> None:
        self._check_fitted()
        self.F_ = self._weights_matrix(value).copy()

    @property
    def n_weights(self) -> int:
        """Length of :attr:`weights`."""
        self._weights_matrix(None)
        return self.n_basis * self.D_

    # ------------------------------------------------------------------ fit
    def fit(self, demos: Any, end: End = "goal") -> DMP:
        """Learn the forcing term from one or several demos (eq. 12).

        Each demo gives targets ``(x'' - kp (g - x) + kv x') / a`` in normalized time
        (its own duration, start and goal); the targets of all demos are regressed together.

        Args:
            demos: :class:`~occtrl.data.Demos`, a ``Demo``, (t, x) pairs, or (T, D) arrays.
            end: what the fitted DMP does at ``t = tau`` (the default rollout from the first
                demo's start state, on the demos' grid; the amplitude scaling carries it to
                every goal): "goal": it is at the goal and the forcing has vanished,
                ``f(s_tau) = 0``; "rest": also at zero velocity (converged); "free": the
                unconstrained regression. The constraints are exact (least squares on the
                null space of the constraint rows); LWR weights are projected onto them with
                the least change of the fitted forcing. Ignored by the GMR forcing.

        Raises:
            InputError: NaN, too few samples, (amplitude scaling) a demo whose goal equals
                its start in some dimension, or an unknown ``end``.
        """
        if end not in ("goal", "rest", "free"):
            raise InputError(f"end must be 'goal', 'rest' or 'free', got {end!r}")
        demos = as_demos(demos)
        self.D_ = demos.D
        S, Fs = [], []
        for i, d in enumerate(demos):
            tau = d.duration
            gd = self.given_derivatives
            x, dx, ddx = d.x, d.derivative(1, given=gd) * tau, d.derivative(2, given=gd) * tau**2
            x0, g = x[0], x[-1]
            a = self._amplitude(x0, g, extent=np.ptp(x, axis=0), what=f"demo {i}")
            s = self.phase(d.t - d.t[0], tau)
            f = (ddx - self.stiffness * (g - x) + self.damping * dx) / a  # eq. (12), X^O
            S.append(s)
            Fs.append(f)
        s, f = np.concatenate(S), np.vstack(Fs)
        lengths = [d.T for d in demos]
        self.start_, self.goal_ = demos[0].x[0].copy(), demos[0].x[-1].copy()
        self.tau_ = float(np.mean([d.duration for d in demos]))
        self.T_ = int(round(np.mean([d.T for d in demos])))
        self._v0 = demos[0].derivative(1, given=self.given_derivatives)[0] * demos[0].duration
        if self.forcing == "gmr":
            self._fit_gmr(s, f, lengths)
        elif self.regression == "lwr":
            # eq. (12): X^I = s, A_k = F_k, W_k = diag(phi_k(s)); local model f = s F_k
            lwr = LWR(degree=1, intercept=False, centered=False, ridge=self.ridge, basis=self.basis)
            lwr.fit(s, f)
            self.F_ = lwr.coef_[:, 0, :].copy()  # (K, D)
        else:
            self.F_ = weighted_least_squares(self._design(s), f, ridge=self.ridge, form="left")
        if self.forcing != "gmr":
            self.F_ = np.asarray(self.F_).reshape(self.n_basis, self.D_)
            if end != "free":
                self.F_ = self._constrain_end(self._design(s), self.F_, end == "rest")
        self._mark_fitted()
        return self

    def _constrain_end(self, Psi_fit: np.ndarray, F0: np.ndarray, rest: bool) -> np.ndarray:
        """The weights closest to ``F0`` in the fitted forcing's metric,
        ``min |Psi_fit (F - F0)|^2``, whose default rollout ends at the goal with
        ``f(s_tau) = 0`` (and ``x'(tau) = 0`` when ``rest``), per dimension.

        The rollout is linear in F: ``x(tau) = x_free(tau) + a X_tau F`` with ``X_tau`` the
        response of the spring-damper to each basis column. With ``C = Q R`` (QR of the
        constraint rows' transpose), ``F = F_p + N z``: ``F_p`` meets the constraints, N spans
        their null space, z is the least-squares fit (global regression: the constrained
        least squares of eq. 12 itself).
        """
        T, K = self.T_, self.n_basis
        h = 1.0 / (T - 1)
        Psi = self._rollout_design(T, h)[1]
        X, V = _sd_rollout(self.stiffness, self.damping, h, np.array(Psi), np.zeros(K), np.zeros(K))
        a = self._amplitude(self.start_, self.goal_)
        xf, vf = _sd_rollout(self.stiffness, self.damping, h, np.broadcast_to(self.stiffness * self.goal_, (T, self.D_)).copy(),
                             self.start_, self._v0)
        rows = [X[-1], Psi[-1]] + ([V[-1]] if rest else [])
        C = np.vstack(rows)  # (r, K)
        if K <= C.shape[0]:
            raise InputError(f"fit(end=...): {C.shape[0]} end constraints need more than {K} basis functions")
        Q, R = np.linalg.qr(C.T, mode="complete")
        r = C.shape[0]
        N = Q[:, r:]
        A = Psi_fit @ N
        F = np.empty_like(F0)
        for d in range(self.D_):
            rhs = np.array([(self.goal_[d] - xf[-1, d]) / a[d], 0.0] + ([-vf[-1, d] / a[d]] if rest else []))
            Fp = Q[:, :r] @ np.linalg.solve(R[:r].T, rhs)
            z = np.linalg.lstsq(A, Psi_fit @ (F0[:, d] - Fp), rcond=None)[0]
            F[:, d] = Fp + N @ z
        return F

    def _amplitude(self, x0: np.ndarray, g: np.ndarray, extent: np.ndarray | None = None, what: str = "rollout") -> np.ndarray:
        if self.scaling == "none":
            return np.ones_like(x0)
        a = g - x0
        scale = np.maximum(np.abs(x0), np.abs(g)) if extent is None else extent
        bad = np.abs(a) <= 1e-9 * np.maximum(scale, 1e-300)
        if bad.any():
            d = int(np.flatnonzero(bad)[0])
            raise InputError(
                f"{what}: goal equals start in dimension {d} ({g[d]:.6g}); the amplitude scaling "
                "(x - x0) / (g - x0) of section 3.3 is undefined there. Use DMP(scaling='none') "
                "to learn or replay movements that return to their start"
            )
        return a

    # ------------------------------------------------------------------ rollout
    def rollout(
        self,
        T: int | None = None,
        goal: np.ndarray | None = None,
        start: np.ndarray | None = None,
        tau: float | None = None,
        duration: float | None = None,
        start_velocity: np.ndarray | None = None,
        weights: np.ndarray | None = None,
        disturbance: Callable[[int, np.ndarray], np.ndarray] | None = None,
        phase_stop_gain: float = 0.0,
        full: bool = False,
        coupling: np.ndarray | None = None,
    ) -> np.ndarray | DMPRollout:
        """Integrate the DMP (exact discretization of eq. 11).

        Args:
            T: number of samples (default: the demos' length).
            goal: new goal ``g`` (D,) (default: the demo's); spatial scaling.
            start: new start ``x0`` (D,) (default: the demo's).
            tau: movement duration in s (default: the demos' mean); temporal scaling.
            duration: time span of the rollout in s (default ``tau``); longer lets the
                attractor settle.
            start_velocity: initial velocity (D,) in units/s. Default: the first demo's
                initial velocity, scaled like the movement (``a_new / a_demo``, and
                ``tau_demo / tau``), so that the DMP starts from the demo's state; pass zeros
                to start at rest.
            weights: forcing parameters (D * K,) or a batch (B, D * K) (default: fitted).
                A batch is rolled out in one vectorized call.
            disturbance: ``disturbance(k, x_k) -> x_actual`` (D,), the position the robot
                really has at step k; with ``phase_stop_gain > 0`` the phase slows down by
                ``1 + gain |x_actual - x_k|^2`` (phase stopping). Sequential path.
            phase_stop_gain: gain in 1/units^2.
            full: return a :class:`DMPRollout` (t, x, dx, s) instead of the positions.
            coupling: optional coupling term c (T, D) added to the transformation system,
                ``tau^2 x'' = kp (g - x) - kv tau x' + a f(s) + c(t)`` (units of x: an
                acceleration times tau^2), e.g. learned by ILC (:class:`~occtrl.refine.ILCDMP`,
                Gams et al. [25]). Piecewise linear between samples, like the forcing term.

        Returns:
            positions (T, D) (or (B, T, D) for a batch of weights), or a ``DMPRollout``.
        """
        self._check_fitted()
        T = check_count(self.T_ if T is None else T, "T", minimum=2)
        tau = self.tau_ if tau is None else check_real(tau, "tau", strict=True, unit="s")
        duration = tau if duration is None else check_real(duration, "duration", strict=True, unit="s")
        if not (np.isfinite(tau) and tau > 0 and np.isfinite(duration) and duration > 0):
            raise InputError(f"tau and duration must be positive, got {tau}, {duration}")
        x0, g, a, v0 = self._start_state(start, goal, start_velocity, tau)
        h = duration / (T - 1) / tau  # step in normalized time
        coupling = None if coupling is None else self._checked_coupling(coupling, T)
        t = np.linspace(0.0, duration, T)
        if disturbance is not None and phase_stop_gain > 0:
            if weights is not None and np.ndim(weights) == 2:
                raise InputError("phase stopping rolls out one parameter vector at a time")
            return self._rollout_phase_stop(t, h, tau, x0, v0, g, a, weights, disturbance, float(phase_stop_gain), full,
                                            coupling)
        batch = None
        if self.forcing == "gmr" and weights is None:
            s = self.phase(t, tau)
            f = self.forcing_term(s)
        else:
            s, Psi = self._rollout_design(T, h)
            F = self._weights_matrix(weights)  # (K, D) or (B, K, D)
            if F.ndim == 3:  # a batch of parameter vectors: one GEMM over all B * D channels
                batch = F.shape[0]
                f = Psi @ np.moveaxis(F, 0, 1).reshape(self.n_basis, batch * self.D_)  # (T, B * D)
            else:
                f = Psi @ F
        x, v = self._transform(h, x0, v0, g, a, f, coupling, batch)
        if full:
            return DMPRollout(t, x, v / tau, s)
        return x

    def _start_state(
        self, start: np.ndarray | None, goal: np.ndarray | None, start_velocity: np.ndarray | None, tau: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Start ``x0``, goal ``g``, amplitude ``a`` and initial velocity in normalized time
        ``v0`` (each (D,)) of a rollout (see :meth:`rollout`)."""
        D = self.D_
        x0 = self.start_ if start is None else _vec(start, D, "start")
        g = self.goal_ if goal is None else _vec(goal, D, "goal")
        a = self._amplitude(x0, g)
        if start_velocity is None:
            # the demo's initial state, scaled like the rest of the movement
            v0 = self._v0 * (a / self._amplitude(self.start_, self.goal_))
        else:
            v0 = _vec(start_velocity, D, "start_velocity") * tau
        return x0, g, a, v0

    def _checked_coupling(self, coupling: np.ndarray, T: int) -> np.ndarray:
        """The coupling term of :meth:`rollout` as a checked (T, D) array."""
        D = self.D_
        coupling = as_array(coupling, "coupling")
        if coupling.ndim == 1 and D == 1:
            coupling = coupling[:, None]
        if coupling.shape != (T, D):
            raise InputError(f"coupling: expected shape ({T}, {D}), got {coupling.shape}")
        check_finite(coupling, "coupling")
        return coupling

    def _transform(
        self, h: float, x0: np.ndarray, v0: np.ndarray, g: np.ndarray, a: np.ndarray, f: np.ndarray,
        coupling: np.ndarray | None, batch: int | None,
    ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
        """Positions and velocities (normalized time) of the transformation system (eq. 11)
        driven by the forcing ``f`` (T, D), or (T, B D) for a ``batch`` of B parameter vectors
        (one filter over all B D channels; results (B, T, D))."""
        if batch is None:
            u = self.stiffness * g + a * f
            if coupling is not None:
                u = u + coupling
            return _sd_rollout(self.stiffness, self.damping, h, u, x0, v0)
        T, D = f.shape[0], self.D_
        u = np.tile(self.stiffness * g, batch) + np.tile(a, batch) * f
        if coupling is not None:
            u = u + np.tile(coupling, (1, batch))
        x, v = _sd_rollout(self.stiffness, self.damping, h, u, np.tile(x0, batch), np.tile(v0, batch))
        return np.moveaxis(x.reshape(T, batch, D), 1, 0), np.moveaxis(v.reshape(T, batch, D), 1, 0)

    def _rollout_phase_stop(
        self, t: np.ndarray, h: float, tau: float, x0: np.ndarray, v0: np.ndarray, g: np.ndarray, a: np.ndarray,
        weights: np.ndarray | None, disturbance: Callable[[int, np.ndarray], np.ndarray], gain: float, full: bool,
        coupling: np.ndarray | None,
    ) -> np.ndarray | DMPRollout:  # fmt: skip
        """The sequential rollout of :func:`~occtrl.models.phase_stopping.phase_stop_rollout`."""
        kp = self.stiffness
        F = None if self.forcing == "gmr" else self._weights_matrix(weights)
        c_k = self.basis.centers[:, 0]
        w_k = self.basis.widths[:, 0]
        s_end = self.phase_end * (1.0 - 1e-9)

        def u_of(sk: float) -> np.ndarray:
            if F is not None and sk < s_end:  # the movement is over: no forcing
                return kp * g
            if F is None:
                f = self._gmr_forcing(np.array([sk]))[0][0]
            else:  # eq. (8) and (11) inlined for one phase value: this runs every step
                lp = -0.5 * ((sk - c_k) / w_k) ** 2
                phi = np.exp(lp - lp.max())
                f = (sk / phi.sum()) * (phi @ F)
            return kp * g + a * f

        cpl = np.zeros((t.size, self.D_)) if coupling is None else coupling
        x, v, s, slow = phase_stop_rollout(kp, self.damping, self.alpha, h, x0, v0, u_of, cpl, disturbance, gain)
        if full:  # v is the derivative in nominal (phase) time: the real one is slower by c
            return DMPRollout(t, x, v / (tau * slow[:, None]), s)
        return x

    # ------------------------------------------------------------------ reference
    def reference(
        self,
        T: int | None = None,
        *,
        dt: float | None = None,
        goal: np.ndarray | None = None,
        start: np.ndarray | None = None,
        tau: float | None = None,
        order: int = 1,
    ) -> Reference:
        """The rolled-out trajectory as a :class:`~occtrl.reference.Reference`.

        Args:
            T: number of steps (default: the demos' length).
            dt: time step in s (default: ``tau / (T - 1)``, the movement over the horizon);
                a horizon ``dt (T - 1)`` longer than ``tau`` lets the attractor settle.
            goal, start, tau: as in :meth:`rollout` (``tau``: the movement's duration).
            order: 1 for positions (n = D), 2 for ``[x, dx]`` (n = 2 D, velocities per s).

        Returns:
            Reference with ``dt``; precision ``precision * I`` for the LWR forcing, the
            inverse of the propagated forcing covariance for the GMR forcing.
        """
        if order not in (1, 2):
            raise InputError(f"order must be 1 or 2, got {order!r}")
        self._check_fitted()
        T = self.T_ if T is None else check_count(T, "T", minimum=2)
        duration = None if dt is None else check_real(dt, "dt", strict=True, unit="s") * (T - 1)
        r = self.rollout(T, goal=goal, start=start, tau=tau, duration=duration, full=True)
        assert isinstance(r, DMPRollout)
        mu = r.x if order == 1 else np.hstack([r.x, r.dx])
        dt = float(r.t[1] - r.t[0])
        if self.forcing == "gmr":
            cov = self._rollout_covariance(r, goal, start, tau, order)
            return Reference.from_covariances(mu, cov, dt=dt)
        n = mu.shape[1]
        return Reference(mu, np.broadcast_to(self.precision * np.eye(n), (mu.shape[0], n, n)), dt=dt)

    # ------------------------------------------------------------------ GMR forcing (Fig. 3)
    def _fit_gmr(self, s: np.ndarray, f: np.ndarray, lengths: list[int]) -> None:
        from .gmm import GMM  # the mixture model lives in its own module

        # GMM on the joint [s, f] (Fig. 3), initialized on equal time segments of each demo
        X = np.column_stack([s, f])
        self.gmm_ = GMM(self.n_components, init="kbins", random_state=0).fit(X, lengths=lengths)
        self.s_min_ = float(s.min())

    def _gmr_forcing(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """GMR forcing mean (T, D) and covariance (T, D, D) at phases s (eq. 18-19).

        Beyond the demonstrated phases (``s < s_min``) the forcing of ``s_min`` is faded out
        linearly in s, as the factor s of eq. (11) does, so that the attractor is reached.
        """
        sc = np.maximum(s, self.s_min_)
        mean, cov = self.gmm_.regress(sc[:, None], in_dims=[0], out_dims=list(range(1, self.D_ + 1)))
        gate = np.minimum(1.0, s / self.s_min_)
        return mean * gate[:, None], cov * (gate**2)[:, None, None]

    def _rollout_covariance(self, r: DMPRollout, goal: np.ndarray | None, start: np.ndarray | None, tau: float | None, order: int) -> np.ndarray:
        """Covariance of the rollout propagated from the GMR forcing covariance.

        The forcing is modelled as ``f_t = mu_t + L_t eps`` with ``L_t L_t^T`` the GMR
        covariance and one ``eps ~ N(0, I)`` for the whole movement (the forcing deviates
        as a smooth function, not as white noise, so the result does not depend on the
        step). The system is linear, so ``x_t = mean_t + S_t eps`` with ``S_t`` the response
        to the inputs ``a * L_t[:, i]``: D extra zero-state rollouts.
        """
        T, D = r.x.shape
        tau = self.tau_ if tau is None else check_real(tau, "tau", strict=True, unit="s")
        x0 = self.start_ if start is None else _vec(start, D, "start")
        g = self.goal_ if goal is None else _vec(goal, D, "goal")
        a = self._amplitude(x0, g)
        _, cov_f = self._gmr_forcing(r.s)
        L = np.linalg.cholesky(cov_f + 1e-12 * np.eye(D))  # (T, D, D)
        h = (r.t[1] - r.t[0]) / tau
        U = (a[None, :, None] * L).reshape(T, D * D)  # columns (d, i): input to dim d from eps_i
        Sx, Sv = _sd_rollout(self.stiffness, self.damping, h, U, np.zeros(D * D), np.zeros(D * D))
        Sx = Sx.reshape(T, D, D)
        if order == 2:
            S = np.concatenate([Sx, Sv.reshape(T, D, D) / tau], axis=1)  # (T, 2D, D)
        else:
            S = Sx
        return S @ np.swapaxes(S, 1, 2)

    # ------------------------------------------------------------------ persistence
    def _config(self) -> dict[str, Any]:
        return {
            "n_basis": self.n_basis,
            "stiffness": self.stiffness,
            "damping": self.damping,
            "alpha": self.alpha,
            "overlap": self.overlap,
            "scaling": self.scaling,
            "regression": self.regression,
            "ridge": self.ridge,
            "forcing": self.forcing,
            "n_components": self.n_components,
            "precision": self.precision,
            "given_derivatives": self.given_derivatives,
        }

    def _state(self) -> dict[str, np.ndarray]:
        st = {"start": self.start_, "goal": self.goal_, "tau": np.array(self.tau_), "T": np.array(self.T_), "v0": self._v0}
        if self.forcing != "gmr":
            st["F"] = self.F_
        else:
            st.update(self._gmr_state())
        return st

    def _set_state(self, state: dict[str, np.ndarray]) -> None:
        self.start_, self.goal_ = state["start"], state["goal"]
        self.tau_, self.T_, self._v0 = float(state["tau"]), int(state["T"]), state["v0"]
        self.D_ = self.start_.size
        if self.forcing != "gmr":
            self.F_ = state["F"]
        else:
            self._set_gmr_state(state)

    def _gmr_state(self) -> dict[str, np.ndarray]:
        g = self.gmm_
        return {"gmm_weights": g.weights_, "gmm_means": g.means_, "gmm_covariances": g.full_covariances_,
                "s_min": np.array(self.s_min_)}

    def _set_gmr_state(self, state: dict[str, np.ndarray]) -> None:
        from .gmm import GMM

        self.gmm_ = GMM.from_params(state["gmm_weights"], state["gmm_means"], state["gmm_covariances"])
        self.s_min_ = float(state["s_min"])

    def _size(self) -> str:
        return f"D={self.D_}, tau={self.tau_:.3g} s"

