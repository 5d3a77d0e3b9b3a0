"""CMA-ES through pycma (the reference implementation; not written again here)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .optimizer import Optimizer


class CMAES(Optimizer):
    """CMA-ES [39] with pycma's ``CMAEvolutionStrategy`` behind the common ask/tell interface.

    The initial covariance Σ is passed to pycma as ``sigma0 = sqrt(max eig Σ)`` and the
    shape ``Σ / sigma0^2`` (pycma's ``CMA_stds`` for a diagonal Σ).

    Args:
        options: extra pycma options.
        **kwargs: see :class:`Optimizer` (``covariance`` is ignored: CMA adapts its own).
    """

    def __init__(self, mean: np.ndarray, cov: Any, options: dict[str, Any] | None = None, **kwargs: Any) -> None:
        import cma  # pycma pulls scipy.stats (seconds): imported when a CMA-ES is made, not with occtrl.refine

        super().__init__(mean, cov, **kwargs)
        sigma0 = float(np.sqrt(np.linalg.eigvalsh(self.cov).max()))
        opts: dict[str, Any] = {"popsize": self.n_samples, "verbose": -9, "seed": int(self.rng.integers(1, 2**31 - 1))}
        d = np.diag(self.cov)
        if np.allclose(self.cov, np.diag(d)):
            opts["CMA_stds"] = np.sqrt(d) / sigma0
        opts.update(options or {})
        self.es = cma.CMAEvolutionStrategy(self.mean.copy(), sigma0, opts)
        self._pending: list[np.ndarray] | None = None

    def ask(self) -> np.ndarray:
        self._pending = self.es.ask()
        return np.array(self._pending)

    def _update(self, samples: np.ndarray, costs: np.ndarray) -> None:
        # pycma needs a full population; dropped rollouts are refilled by resampling
        X = [np.asarray(x) for x in samples]
        f = list(map(float, costs))
        while len(X) < self.es.popsize:
            X.append(np.asarray(self.es.ask(1)[0]))
            f.append(float(np.max(costs)))
        self.es.tell(X, f)
        self.mean = np.array(self.es.mean)
        self.cov = self.es.sigma**2 * np.array(self.es.C)
