"""PoWER: policy learning by weighting exploration with the returns [45]."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import check_count, check_real
from .optimizer import Optimizer
from .weights import power_weights


class PoWER(Optimizer):
    """PoWER: ``μ <- μ + Σ_n w_n (θ_n - μ)`` with ``w_n = r_n / Σ_m r_m`` (section 4.2).

    The update re-uses the ``n_best`` best rollouts seen so far (current and past
    updates), weighting them by their returns: the importance-sampling re-use of the
    original method, which keeps the update in the convex hull of good trials.

    Args:
        eliteness: h of the exponential return transform ``r = exp(-h c~)``.
        n_best: how many of the best past rollouts enter each update.
        **kwargs: see :class:`Optimizer`.
    """

    def __init__(self, mean: np.ndarray, cov: np.ndarray | float, eliteness: float = 10.0, n_best: int = 10, **kwargs: Any) -> None:
        super().__init__(mean, cov, **kwargs)
        self.eliteness = check_real(eliteness, "eliteness")
        self.n_best = check_count(n_best, "n_best")
        self._memory_theta = np.empty((0, self.dim))
        self._memory_cost = np.empty(0)

    def _update(self, samples: np.ndarray, costs: np.ndarray) -> None:
        theta = np.vstack([self._memory_theta, samples])
        cost = np.concatenate([self._memory_cost, costs])
        keep = np.argsort(cost, kind="stable")[: self.n_best]
        self._memory_theta, self._memory_cost = theta[keep], cost[keep]
        w = power_weights(self._memory_cost, self.eliteness)
        self._weighted_step(self._memory_theta, w)

    def get_state(self) -> dict[str, Any]:
        state = super().get_state()
        state["memory_theta"] = self._memory_theta.copy()
        state["memory_cost"] = self._memory_cost.copy()
        return state

    def set_state(self, state: dict[str, Any]) -> None:
        super().set_state(state)
        self._memory_theta = np.array(state["memory_theta"], dtype=float).reshape(-1, self.dim)
        self._memory_cost = np.array(state["memory_cost"], dtype=float)
