"""PI^2 and PI^2-CMA: per-time-step cost-to-go weights (chapter eq. 65)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..exceptions import InputError
from .optimizer import Optimizer
from .weights import cost_to_go, pibb_weights, time_weights


class PI2(Optimizer):
    """PI^2 [8] with the covariance adaptation of PI^2-CMA [87] (eq. 65).

    ``tell`` takes per-time-step costs (N, T). At every step t the cost-to-go
    ``S_{n,t}`` gives weights ``w_{n,t}`` (exponentiated, normalized); the per-step
    mean ``μ_t = Σ_n w_{n,t} θ_n`` and covariance ``Σ_t`` are averaged over time with
    ``w_t = (T - t) / Σ_s (T - s)``, t = 1..T (:func:`~occtrl.refine.weights.time_weights`:
    earlier steps influence more of the motion, the last step none).

    Args:
        eliteness: h of the exponential weighting.
        activations: optional (T, P) basis activations ``ψ_j(t)``: with them each
            parameter is averaged over time with ``w_t ψ_j(t)`` (the original PI^2
            projection for basis-function policies) instead of ``w_t`` alone.
        **kwargs: see :class:`Optimizer`; ``covariance=CovarianceUpdate("adapt")`` gives PI^2-CMA.
    """

    needs_step_costs = True

    def __init__(self, mean: np.ndarray, cov: np.ndarray | float, eliteness: float = 10.0, activations: np.ndarray | None = None, **kwargs: Any) -> None:
        super().__init__(mean, cov, **kwargs)
        self.eliteness = float(eliteness)
        self.activations = None if activations is None else np.array(activations, dtype=float)
        if self.activations is not None and (self.activations.ndim != 2 or self.activations.shape[1] != self.dim):
            raise InputError(f"activations: expected (T, {self.dim}), got {self.activations.shape}")

    def _update(self, samples: np.ndarray, costs: np.ndarray) -> None:
        if costs.ndim == 1:
            costs = costs[:, None]
        T = costs.shape[1]
        W = pibb_weights(cost_to_go(costs), self.eliteness)  # (N, T): w_{n,t}
        eps = samples - self.mean
        wt = time_weights(T)
        mu_t = W.T @ samples  # (T, P)
        if self.activations is not None:
            if self.activations.shape[0] != T:
                raise InputError(f"activations have {self.activations.shape[0]} steps, costs {T}")
            g = wt[:, None] * self.activations
            g = g / np.maximum(g.sum(axis=0), 1e-300)
            new_mean = (g * mu_t).sum(axis=0)
        else:
            new_mean = wt @ mu_t
        # Σ = Σ_t w_t Σ_n w_{n,t} ε_n ε_n^T  ==  ε^T diag(W w_t) ε
        w_eff = W @ wt
        weighted_cov = (w_eff[:, None] * eps).T @ eps
        self.mean = new_mean
        self.cov = self.covariance(self.cov, weighted_cov)
