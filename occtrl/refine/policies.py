"""Policies to refine by reward-weighted optimization (section 4.2): a parameter vector θ
mapped to trajectories, and a user cost of the trajectories.

Each policy is a vectorized cost ``policy(thetas (N, P)) -> (N,)`` (or (N, T) per-step
costs for PI^2), ready for ``optimize(..., vectorized=True)``, plus the natural starting
point ``theta0`` and, for ProMP, the natural exploration covariance (the demonstrations'
own variability of the weights).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..exceptions import InputError
from ..models.dmp import DMP
from ..models.promp import ProMP


class _Policy:
    def __init__(self, cost: Callable[[np.ndarray], np.ndarray]) -> None:
        if not callable(cost):
            raise InputError("cost must be a function of trajectories (N, T, D) -> (N,) or (N, T)")
        self.cost = cost

    def trajectories(self, thetas: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def __call__(self, thetas: np.ndarray) -> np.ndarray:
        th = np.atleast_2d(np.asarray(thetas, dtype=float))
        if th.shape[1] != self.theta0.size:
            raise InputError(f"thetas: expected (N, {self.theta0.size}), got {th.shape}")
        out = np.asarray(self.cost(self.trajectories(th)), dtype=float)
        if out.shape[0] != th.shape[0]:
            raise InputError(f"cost returned {out.shape[0]} values for {th.shape[0]} rollouts")
        return out

    theta0: np.ndarray


class DMPPolicy(_Policy):
    """θ = the forcing weights of a fitted :class:`~occtrl.models.DMP` (its ``weights`` layout).

    Args:
        dmp: a fitted DMP (not modified).
        cost: ``cost(y (N, T, D)) -> (N,)`` or per-step (N, T).
        **rollout: arguments of ``dmp.rollout`` (``T``, ``goal``, ``start``, ``tau``, ...).
    """

    def __init__(self, dmp: DMP, cost: Callable[[np.ndarray], np.ndarray], **rollout: Any) -> None:
        super().__init__(cost)
        self.dmp, self.rollout_args = dmp, rollout
        self.theta0 = dmp.weights.copy()

    def trajectories(self, thetas: np.ndarray) -> np.ndarray:
        """Rollouts of many weight vectors at once, (N, T, D)."""
        y = self.dmp.rollout(weights=np.atleast_2d(thetas), **self.rollout_args)
        return y if y.ndim == 3 else y[None]


class ProMPPolicy(_Policy):
    """θ = the mean weights of a fitted :class:`~occtrl.models.ProMP` (flat, its ``mean_w``
    layout); the trajectory is ``Psi θ`` (eq. 31) on ``T`` steps.

    Attributes:
        exploration: the ProMP's weight covariance, a search covariance that explores
            along the demonstrated variations (minimal intervention in parameter space).
    """

    def __init__(self, promp: ProMP, cost: Callable[[np.ndarray], np.ndarray], T: int = 200) -> None:
        super().__init__(cost)
        self.promp, self.T = promp, int(T)
        self.theta0 = np.array(promp.mean_w, dtype=float).ravel()
        self.exploration = np.array(promp.cov_w, dtype=float)
        self._Phi = promp._phase_basis(self.T)

    def trajectories(self, thetas: np.ndarray) -> np.ndarray:
        W = np.atleast_2d(thetas).reshape(-1, self.promp.n_basis, self.promp.D_)
        return np.einsum("tk,nkd->ntd", self._Phi, W)
