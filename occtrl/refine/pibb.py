"""PI^BB: policy improvement with black-box optimization (exponentiated normalized costs)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .optimizer import Optimizer
from .weights import pibb_weights


class PIBB(Optimizer):
    """PI^BB [88]: ``w_n ∝ exp(-h (c_n - min c)/(max c - min c))``, then eq. 64.

    With ``CovarianceUpdate("adapt")`` this is the black-box form of PI^2-CMA.

    Args:
        eliteness: h (larger: greedier weights).
        **kwargs: see :class:`Optimizer`.
    """

    def __init__(self, mean: np.ndarray, cov: np.ndarray | float, eliteness: float = 10.0, **kwargs: Any) -> None:
        super().__init__(mean, cov, **kwargs)
        self.eliteness = float(eliteness)

    def _update(self, samples: np.ndarray, costs: np.ndarray) -> None:
        self._weighted_step(samples, pibb_weights(costs, self.eliteness))
