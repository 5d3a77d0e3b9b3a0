"""How the search covariance changes after an update: fixed, decay, or adaptation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import check_real, finite_array
from ..exceptions import InputError


@dataclass(frozen=True)
class CovarianceUpdate:
    """A covariance update rule with a floor.

    Args:
        mode: ``"fixed"`` (never changes), ``"decay"`` (``Σ <- decay^2 Σ``) or ``"adapt"``
            (``Σ <- (1 - lr) Σ + lr Σ_w``, with ``Σ_w`` the reward-weighted sample covariance
            around the *old* mean, eq. 64).
        decay: factor per update for ``"decay"`` (0 < decay <= 1).
        learning_rate: low-pass factor in [0, 1] for ``"adapt"``.
        floor: minimum eigenvalue of the covariance, in squared parameter units; the
            covariance is projected to keep every eigenvalue >= floor, so it never becomes
            indefinite or collapses.
        diagonal_only: keep only the diagonal of ``Σ_w``.
    """

    mode: str = "adapt"
    decay: float = 0.9
    learning_rate: float = 0.5
    floor: float = 1e-6
    diagonal_only: bool = False

    def __post_init__(self) -> None:
        if self.mode not in ("fixed", "decay", "adapt"):
            raise InputError(f"covariance mode must be 'fixed', 'decay' or 'adapt', got {self.mode!r}")
        if not 0.0 < self.decay <= 1.0:
            raise InputError(f"decay must be in (0, 1], got {self.decay}")
        if not 0.0 <= self.learning_rate <= 1.0:
            raise InputError(f"learning_rate must be in [0, 1], got {self.learning_rate}")
        if not self.floor >= 0.0:
            raise InputError(f"floor must be >= 0, got {self.floor}")

    def __call__(self, cov: np.ndarray, weighted_cov: np.ndarray | None) -> np.ndarray:
        """The next covariance from the current one and the weighted sample covariance."""
        if self.mode == "fixed":
            new = cov
        elif self.mode == "decay":
            new = self.decay**2 * cov
        else:
            if weighted_cov is None:
                raise InputError("adapt needs the weighted sample covariance")
            W = np.diag(np.diag(weighted_cov)) if self.diagonal_only else weighted_cov
            new = (1.0 - self.learning_rate) * cov + self.learning_rate * W
        return floor_eigenvalues(new, self.floor)


def floor_eigenvalues(cov: np.ndarray, floor: float) -> np.ndarray:
    """Symmetrize and lift every eigenvalue below ``floor`` to ``floor``.

    Raises:
        InputError: ``cov`` not a finite square (P, P) array with P >= 1, or ``floor``
            not finite and >= 0.
    """
    cov = finite_array(cov, "cov", ndim=2)
    if cov.shape[0] != cov.shape[1] or cov.shape[0] == 0:
        raise InputError(f"cov: expected a square (P, P) matrix, got shape {cov.shape}")
    floor = check_real(floor, "floor (an eigenvalue)")
    S = 0.5 * (cov + cov.T)
    w, V = np.linalg.eigh(S)
    if w.min() >= floor:
        return S
    out = (V * np.maximum(w, floor)) @ V.T
    return 0.5 * (out + out.T)
