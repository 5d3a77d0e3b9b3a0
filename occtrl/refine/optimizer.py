"""Base of the reward-weighted optimizers: a Gaussian search distribution with ask/tell (eq. 64).

Each update samples ``θ_n ~ N(μ, Σ)`` (``ask``), evaluates them elsewhere (the caller, or
:func:`occtrl.refine.optimize` on an executor), and hands back their costs (``tell``).
Lower cost is better. Non-finite costs (a rollout that raised or returned NaN) are
dropped from the update and counted, never averaged in.
"""

from __future__ import annotations

import warnings
from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from .._validation import as_array, check_count, check_real, finite_array
from ..exceptions import InputError
from .covariance_update import CovarianceUpdate, floor_eigenvalues


class Optimizer(ABC):
    """Gaussian search over a parameter vector θ (P,).

    Args:
        mean: initial mean μ (P,).
        cov: initial covariance Σ (P, P), or a scalar (times identity), in squared parameter units.
        n_samples: rollouts per update N_s.
        covariance: the covariance update rule (see :class:`CovarianceUpdate`).
        random_state: seed or ``numpy.random.Generator``.
        mirrored: draw antithetic pairs ``μ ± ε`` (halves the variance of the update's
            linear term at no extra rollout).

    Attributes:
        mean, cov: current search distribution (copies of what was given).
        n_updates, n_rollouts: counters; ``history``: one dict per update.
        best_theta, best_cost: the best rollout seen so far.
    """

    #: whether ``tell`` wants per-time-step costs (N, T) (PI^2); others sum them.
    needs_step_costs = False

    def __init__(
        self,
        mean: np.ndarray,
        cov: np.ndarray | float,
        n_samples: int = 10,
        covariance: CovarianceUpdate | None = None,
        random_state: int | np.random.Generator | None = None,
        mirrored: bool = False,
    ) -> None:
        self.mirrored = bool(mirrored)
        self.mean = finite_array(mean, "mean", ndim=1)
        P = self.mean.size
        if P == 0:
            raise InputError("mean: expected at least one parameter, got an empty vector")
        cov_arr = as_array(cov, "cov")
        cov_arr = check_real(cov_arr[()], "cov (a variance)") * np.eye(P) if cov_arr.ndim == 0 else finite_array(cov_arr, "cov", ndim=2)
        if cov_arr.shape != (P, P):
            raise InputError(f"cov: expected ({P}, {P}), got {cov_arr.shape}")
        self.covariance = covariance or CovarianceUpdate()
        if np.linalg.eigvalsh(0.5 * (cov_arr + cov_arr.T)).min() <= 0:
            raise InputError("cov: the initial covariance must be positive definite (a zero-variance start cannot explore)")
        self.cov = floor_eigenvalues(cov_arr, self.covariance.floor)
        self.n_samples = check_count(n_samples, "n_samples", minimum=2)
        self.rng = random_state if isinstance(random_state, np.random.Generator) else np.random.default_rng(random_state)
        self.n_updates = 0
        self.n_rollouts = 0
        self.history: list[dict[str, Any]] = []
        self.best_theta = self.mean.copy()
        self.best_cost = np.inf

    @property
    def dim(self) -> int:
        """Number of parameters P."""
        return self.mean.size

    def ask(self) -> np.ndarray:
        """Draw ``n_samples`` parameter vectors, shape (N_s, P)."""
        L = np.linalg.cholesky(self.cov)
        if self.mirrored:
            half = self.rng.standard_normal(((self.n_samples + 1) // 2, self.dim)) @ L.T
            return self.mean + np.vstack([half, -half])[: self.n_samples]
        return self.mean + self.rng.standard_normal((self.n_samples, self.dim)) @ L.T

    def tell(self, samples: np.ndarray, costs: np.ndarray) -> None:
        """Update the search distribution from evaluated samples.

        Args:
            samples: (N, P) parameter vectors (as returned by :meth:`ask`).
            costs: (N,) total costs, or (N, T) per-time-step costs.
        """
        samples = finite_array(samples, "samples", ndim=2)
        costs = as_array(costs, "costs")
        if costs.ndim not in (1, 2):
            raise InputError(f"tell: costs: expected (N,) or (N, T), got shape {costs.shape}")
        if samples.shape[1] != self.dim or costs.shape[0] != samples.shape[0] or costs.ndim not in (1, 2):
            raise InputError(f"tell: samples {samples.shape} and costs {costs.shape} do not match (P={self.dim})")
        ok = np.isfinite(costs) if costs.ndim == 1 else np.isfinite(costs).all(axis=1)
        dropped = int((~ok).sum())
        if dropped:
            warnings.warn(f"update {self.n_updates}: {dropped} rollout(s) with non-finite cost dropped", RuntimeWarning, stacklevel=2)
        if ok.sum() < 2:
            raise InputError(f"update {self.n_updates}: fewer than 2 rollouts with finite cost; distribution kept")
        samples, costs = samples[ok], costs[ok]
        total = costs if costs.ndim == 1 else costs.sum(axis=1)
        i = int(np.argmin(total))
        if total[i] < self.best_cost:
            self.best_cost, self.best_theta = float(total[i]), samples[i].copy()
        if costs.ndim == 2 and not self.needs_step_costs:
            costs = total
        self._update(samples, costs)
        self.n_updates += 1
        self.n_rollouts += int(ok.size)
        self.history.append(
            {
                "update": self.n_updates,
                "rollouts": self.n_rollouts,
                "cost_min": float(total.min()),
                "cost_median": float(np.median(total)),
                "dropped": dropped,
                "cov_trace": float(np.trace(self.cov)),
            }
        )

    @abstractmethod
    def _update(self, samples: np.ndarray, costs: np.ndarray) -> None:
        """Set ``self.mean`` and ``self.cov`` from finite samples and costs."""

    # helpers shared by the weighted-averaging family
    def _weighted_step(self, samples: np.ndarray, w: np.ndarray) -> None:
        eps = samples - self.mean
        weighted_cov = (w[:, None] * eps).T @ eps
        self.mean = w @ samples
        self.cov = self.covariance(self.cov, weighted_cov)

    # -- resumable state
    def get_state(self) -> dict[str, Any]:
        """Everything needed to resume (a plain dict; arrays are copies)."""
        return {
            "mean": self.mean.copy(),
            "cov": self.cov.copy(),
            "n_updates": self.n_updates,
            "n_rollouts": self.n_rollouts,
            "history": [dict(h) for h in self.history],
            "best_theta": self.best_theta.copy(),
            "best_cost": self.best_cost,
            "rng": self.rng.bit_generator.state,
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`get_state` returned."""
        self.mean = np.array(state["mean"], dtype=float)
        self.cov = np.array(state["cov"], dtype=float)
        self.n_updates = int(state["n_updates"])
        self.n_rollouts = int(state["n_rollouts"])
        self.history = [dict(h) for h in state["history"]]
        self.best_theta = np.array(state["best_theta"], dtype=float)
        self.best_cost = float(state["best_cost"])
        self.rng.bit_generator.state = state["rng"]

    def __repr__(self) -> str:
        return f"{type(self).__name__}(P={self.dim}, n_samples={self.n_samples}, updates={self.n_updates}, cov={self.covariance.mode})"
