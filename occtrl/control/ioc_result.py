"""The result of an inverse optimal control estimator (:mod:`occtrl.control.ioc`): recovered LQT weights."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..exceptions import InputError
from ..reference import Reference


@dataclass
class IOCResult:
    """Recovered LQT weights.

    Attributes:
        Q: precisions per segment (S, n, n), scale fixed by ``trace(R) = m``.
        R: control weight (m, m) (None for :func:`ioc_variability`).
        mu: targets (T, n) used or estimated (per segment targets broadcast to steps).
        segments: segment label of each step (T,), -1 on free steps.
        residual: the method's objective at the solution: relative KKT residual
            ``|R u - B' lambda| / |R u|`` (kkt), RMS state mismatch (bilevel), ``nan``
            (variability).
        kkt_residual: relative KKT residual of the demos under the recovered weights
            (every method, when a system is given; else ``nan``).
        method: ``"variability"``, ``"kkt"`` or ``"bilevel"``.
        info: solver details (status, iterations, whether a projection was needed; for
            bilevel ``"status"`` is IPOPT's, or ``"Start_Fits_Exactly"`` when the initial
            weights already explain the demos to rounding and are returned as they are).
    """

    Q: np.ndarray
    R: np.ndarray | None
    mu: np.ndarray
    segments: np.ndarray
    residual: float
    kkt_residual: float
    method: str
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def Q_t(self) -> np.ndarray:
        """Precision of every step (T, n, n), zero on free steps."""
        n = self.Q.shape[-1]
        Qt = np.zeros((self.segments.size, n, n))
        on = self.segments >= 0
        Qt[on] = self.Q[self.segments[on]]
        return Qt

    def relative_error(self, Q_true: np.ndarray, R_true: float | np.ndarray) -> np.ndarray:
        """Relative Frobenius error of ``Q`` per segment against true weights, at the same scale.

        Args:
            Q_true: true precisions per segment (S, n, n).
            R_true: true control weight, scalar or (m, m); both are rescaled to
                ``trace(R) = m`` before comparing.

        Returns:
            errors (S,).
        """
        Q_true = np.asarray(Q_true, float)
        m = self.R.shape[0] if self.R is not None else 1
        R_true = np.asarray(R_true, float)
        tr = float(R_true) * m if R_true.ndim == 0 else float(np.trace(R_true))
        truth = Q_true * m / tr
        own = self.Q * (m / np.trace(self.R) if self.R is not None else 1.0)
        return np.linalg.norm(own - truth, axis=(1, 2)) / np.linalg.norm(truth, axis=(1, 2))

    def reference(self, T: int | None = None, *, dt: float | None = None) -> Reference:
        """The recovered cost as a :class:`Reference` (targets ``mu``, precisions ``Q_t``)
        over the demonstrations' horizon (``T``, if given, must match it)."""
        if T is not None and T != len(self.mu):
            raise InputError(f"reference: the recovered cost is over T={len(self.mu)} steps, got T={T}")
        return Reference(self.mu, self.Q_t, states=self.segments, dt=dt)
