"""The result of :func:`~occtrl.control.lqt.lqt`: trajectory, policy, value function, eq. (52)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._validation import as_array, check_finite
from ..exceptions import InputError
from ..reference import Reference
from . import _riccati
from .banded_kkt import BandedKKT
from .system import LinearSystem, compact_matrices


@dataclass(frozen=True, eq=False)
class LQTSolution:
    """Result of :func:`~occtrl.control.lqt.lqt` (immutable; its arrays are read-only).

    As a controller it is called ``u = solution(t, x)``: the feedback command of the
    recursive or augmented policy at step ``t``.

    Attributes:
        x: optimal states (T, n), ``x[0] = x0``.
        u: optimal controls (T-1, m).
        method: the solver used.
        reference: the Reference tracked (over the state).
        system: the system.
        R: control weights (m, m) or (T-1, m, m).
        K: feedback gains (T-1, m, n) of the policy ``u_t = k_t - K_t x_t`` (recursive and
            augmented methods; None for batch, which is open loop).
        k: feedforward terms (T-1, m) of that policy (None for batch).
        P: value matrices (T, n, n) of ``V_t(x) = x' P_t x - 2 p_t' x + c_t`` (recursive);
            (T, n+1, n+1) on ``[x; 1]`` without the constant of the cost (augmented); None for batch.
        p: value linear terms (T, n) (recursive only).
        backend: ``"c"`` or ``"numpy"`` for the Riccati loop, ``"banded"`` for batch.
        K_augmented: ``K~`` (T-1, m, n+1) of ``u_t = -K~_t [x_t; 1]`` (eq. 62-63, augmented only).
    """

    x: np.ndarray
    u: np.ndarray
    method: str
    reference: Reference
    system: LinearSystem
    R: np.ndarray
    K: np.ndarray | None = None
    k: np.ndarray | None = None
    P: np.ndarray | None = None
    p: np.ndarray | None = None
    backend: str = ""
    K_augmented: np.ndarray | None = None
    kkt: BandedKKT | None = field(default=None, repr=False)
    _cache: dict[str, Any] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        for name in ("x", "u", "R", "K", "k", "P", "p", "K_augmented"):
            value = getattr(self, name)
            if value is not None:
                value.setflags(write=False)

    @property
    def T(self) -> int:
        return self.x.shape[0]

    @property
    def feedforward(self) -> np.ndarray:
        """The chapter's ``f_t`` of ``u_t = K_t (mu_t - x_t) + f_t`` (eq. 55, 57), (T-1, m)."""
        self._need_gains("feedforward")
        return self.k - np.einsum("tij,tj->ti", self.K, self.reference.mu[:-1])

    def __call__(self, t: int, x: np.ndarray) -> np.ndarray:
        """Feedback command ``u_t = k_t - K_t x`` at step ``t`` for a measured state.

        Args:
            t: step, ``0 <= t < T-1`` (negative counts from the end).
            x: state (n,) or states (N, n).

        Returns:
            control (m,) or (N, m).
        """
        self._need_gains("the feedback policy")
        T1 = self.T - 1
        if isinstance(t, (bool, np.bool_)) or not isinstance(t, (int, np.integer)):
            raise InputError(f"LQT policy: step t must be an integer, got {type(t).__name__} {t!r}")
        if not -T1 <= t < T1:
            raise InputError(f"LQT policy: step {t} outside 0 .. {T1 - 1}")
        if not (type(x) is np.ndarray and x.dtype == np.float64):  # (the per-step case reads x as it is)
            x = as_array(x, "LQT policy: x")
        n = self.K.shape[-1]
        if x.shape[-1:] != (n,) or x.ndim > 2:
            raise InputError(f"LQT policy: x: expected a state ({n},) or states (N, {n}), got shape {x.shape}")
        if not math.isfinite(x.sum()):  # one reduction: NaN and inf propagate
            raise InputError("LQT policy: x: non-finite state")
        return self.k[t] - x @ self.K[t].T

    def cost(self, x: np.ndarray | None = None, u: np.ndarray | None = None) -> float:
        """Cost (eq. 47) of a trajectory (default: this solution), the ``x_0`` term included."""
        x = self.x if x is None else np.asarray(x, float)
        u = self.u if u is None else np.asarray(u, float)
        e = self.reference.mu - x
        R = np.broadcast_to(self.R, (self.T - 1, *self.R.shape[-2:]))
        return float(np.einsum("ti,tij,tj->", e, self.reference.Q, e) + np.einsum("ti,tij,tj->", u, R, u))

    def rollout(self, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Trajectory from another start: the feedback policy (recursive, augmented) or the
        exact re-solve with the kept factorization (batch) — the same optimum for this model.

        Args:
            x0: initial state (n,), or a batch (N, n).

        Returns:
            ``x`` (T, n) and ``u`` (T-1, m), or (N, T, n) and (N, T-1, m).
        """
        n = self.system.n
        x0 = as_array(x0, "x0")
        if x0.shape[-1:] != (n,) or x0.ndim not in (1, 2):
            raise InputError(f"x0: expected shape ({n},) or (N, {n}), got {x0.shape}")
        check_finite(np.atleast_2d(x0), "x0")
        if self.kkt is not None:
            return self.kkt.solve(np.atleast_2d(x0), self.reference, batch=x0.ndim == 2)
        A, B = compact_matrices(self.system, self.T)
        return _riccati.rollout(A, B, self.K, self.k, x0)

    def _need_gains(self, what: str) -> None:
        if self.K is None:
            raise InputError(f"{what}: the batch solution is open loop; use method='recursive' for gains")

    # -- eq. (52): distributions of the batch solution
    def _covariances(self) -> tuple[np.ndarray, np.ndarray]:
        if self.kkt is None:
            raise InputError("covariances (eq. 52) are computed by the batch method: use method='batch'")
        if "cov" not in self._cache:
            cu, cx = self.kkt.covariances()
            cu.setflags(write=False)
            cx.setflags(write=False)
            self._cache["cov"] = cu, cx
        return self._cache["cov"]

    @property
    def cov_u(self) -> np.ndarray:
        """Control-space covariance ``(S^u' Q S^u + R)^{-1}`` (eq. 52 with sigma = 1), ((T-1) m, (T-1) m).

        Computed on first access from the kept factorization (batch method only); O(T^2) memory.
        """
        return self._covariances()[0]

    @property
    def cov_x(self) -> np.ndarray:
        """State-space covariance ``S^u (S^u' Q S^u + R)^{-1} S^u'`` (eq. 52, sigma = 1), (T n, T n).

        Rows and columns of ``x_0`` are zero (the start is given).
        """
        return self._covariances()[1]

    def covariances(self, sigma: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """``(sigma cov_u, sigma cov_x)`` (eq. 52); per-step state covariances are the
        diagonal blocks ``cov_x.reshape(T, n, T, n)[t, :, t]``."""
        cu, cx = self._covariances()
        return sigma * cu, sigma * cx

    def sample(
        self, n_samples: int, sigma: float = 1.0, random_state: np.random.Generator | int | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Draw trajectories from ``N(u_hat, Sigma^u)`` mapped through the dynamics (eq. 51-52).

        Args:
            n_samples: number of trajectories.
            sigma: scale of the covariance (the chapter's sigma).
            random_state: numpy Generator or seed.

        Returns:
            states (n_samples, T, n) and controls (n_samples, T-1, m).
        """
        rng = np.random.default_rng(random_state)
        S = sigma * self.cov_u
        w, V = np.linalg.eigh(S)  # PSD square root: robust where S is nearly singular
        L = V * np.sqrt(np.clip(w, 0.0, None))
        u = self.u.reshape(-1) + rng.standard_normal((n_samples, S.shape[0])) @ L.T
        u = u.reshape(n_samples, self.T - 1, -1)
        A, B = self.system.matrices(self.T)
        x = np.empty((n_samples, self.T, self.system.n))
        x[:, 0] = self.x[0]
        for t in range(self.T - 1):
            x[:, t + 1] = x[:, t] @ A[t].T + u[:, t] @ B[t].T
        return x, u

    def __repr__(self) -> str:
        n, m = self.system.n, self.system.m
        return f"LQTSolution(method={self.method!r}, T={self.T}, n={n}, m={m}, cost={self.cost():.6g})"
