"""Cross-entropy method: elite averaging (chapter eq. 64 with w_n = 1/N_e on the elites)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import check_count
from .optimizer import Optimizer
from .weights import cem_weights


class CEM(Optimizer):
    """CEM.

    Args:
        n_elite: number of elites N_e averaged per update.
        **kwargs: see :class:`Optimizer`.
    """

    def __init__(self, mean: np.ndarray, cov: np.ndarray | float, n_elite: int = 5, **kwargs: Any) -> None:
        super().__init__(mean, cov, **kwargs)
        self.n_elite = check_count(n_elite, "n_elite (elites among n_samples)", 1, self.n_samples)

    def _update(self, samples: np.ndarray, costs: np.ndarray) -> None:
        # rollouts with non-finite cost were dropped by tell(): the elites are among the rest
        self._weighted_step(samples, cem_weights(costs, min(self.n_elite, len(costs))))
