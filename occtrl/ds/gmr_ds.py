"""GMR-DS: an autonomous system ``xdot = E[xdot | x]`` from a GMM on ``[x, xdot]``
(chapter section 3.8, eq. 45). Not stable in general: the baseline of the benchmark.

Eq. 45 writes GMR on ``[x, xdot]`` as a state-dependent mixture of linear systems,

    xdot = sum_k h_k(x) (A_k x + b_k),   A_k = S_k^{xdot x} (S_k^x)^{-1},
    b_k = mu_k^xdot - A_k mu_k^x,

with ``h_k(x)`` proportional to ``pi_k N(x | mu_k^x, S_k^x)``. :class:`LinearMixture` holds that
form (precomputed once, evaluated at every integration step); it equals
:func:`occtrl.models.gmr` on the same mixture (tested) and is shared with SEDS, whose
parameters are exactly ``(pi_k, mu_k^x, S_k^x, A_k)`` with ``b_k = -A_k x*``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validation import check_count, check_real
from ..data import Demo, Demos
from ..exceptions import InputError
from ..models import GMM
from .policy import Policy
from .training_data import TrainingData, training_data


@dataclass(frozen=True)
class LinearMixture:
    """``xdot = sum_k h_k(x) (A_k x + b_k)`` (eq. 45).

    Attributes:
        priors: pi_k, shape (K,).
        means: mu_k^x, shape (K, D).
        covariances: S_k^x, shape (K, D, D).
        A: shape (K, D, D); b: shape (K, D).
    """

    priors: np.ndarray
    means: np.ndarray
    covariances: np.ndarray
    A: np.ndarray
    b: np.ndarray

    @classmethod
    def from_joint(cls, priors: np.ndarray, means: np.ndarray, covariances: np.ndarray) -> LinearMixture:
        """From a GMM on ``[x, xdot]``: means (K, 2D), covariances (K, 2D, 2D)."""
        D = means.shape[1] // 2
        Sxx, Svx = covariances[:, :D, :D], covariances[:, D:, :D]
        A = np.linalg.solve(Sxx, np.swapaxes(Svx, 1, 2)).swapaxes(1, 2)  # Svx Sxx^{-1} (Sxx symmetric)
        b = means[:, D:] - np.einsum("kij,kj->ki", A, means[:, :D])
        return cls(np.asarray(priors, float), means[:, :D].copy(), Sxx.copy(), A, b)

    def joint(self, cond_cov: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The GMM on ``[x, xdot]`` with these linear systems and conditional covariances
        ``S_k^{xdot | x}`` (K, D, D): ``(priors (K,), means (K, 2D), covariances (K, 2D, 2D))``."""
        mv = np.einsum("kij,kj->ki", self.A, self.means) + self.b
        SA = self.covariances @ np.swapaxes(self.A, 1, 2)  # S^x A^T
        top = np.concatenate([self.covariances, SA], axis=2)
        bot = np.concatenate([np.swapaxes(SA, 1, 2), self.A @ SA + cond_cov], axis=2)
        return self.priors.copy(), np.hstack([self.means, mv]), np.concatenate([top, bot], axis=1)

    def __post_init__(self) -> None:
        # log N(x | mu_k, S_k) = c_k - (x^T P_k x - 2 x^T P_k mu_k + mu_k^T P_k mu_k) / 2 as two
        # matrix products over all (n, k) at once: the integration loop calls this every step
        K, D = self.means.shape
        L = np.linalg.cholesky(self.covariances)
        Linv = np.linalg.inv(L)
        P = np.swapaxes(Linv, 1, 2) @ Linv  # precisions
        Pm = np.einsum("kij,kj->ki", P, self.means)
        logdet = 2.0 * np.log(np.diagonal(L, axis1=1, axis2=2)).sum(1)
        with np.errstate(divide="ignore"):
            c = np.log(self.priors) - 0.5 * logdet - 0.5 * np.einsum("ki,ki->k", self.means, Pm)
        object.__setattr__(self, "_P", P.reshape(K, D * D).T.copy())  # (D^2, K)
        object.__setattr__(self, "_Pm", Pm.T.copy())  # (D, K)
        object.__setattr__(self, "_c", c)
        object.__setattr__(self, "_At", np.swapaxes(self.A, 1, 2).transpose(1, 0, 2).reshape(D, K * D).copy())

    def weights(self, x: np.ndarray) -> np.ndarray:
        """Activations ``h_k(x)``, shape (N, K); rows sum to one (log-domain)."""
        xx = (x[:, :, None] * x[:, None, :]).reshape(x.shape[0], -1)
        logp = self._c[None] - 0.5 * (xx @ self._P) + x @ self._Pm
        logp -= logp.max(axis=1, keepdims=True)
        h = np.exp(logp)
        return h / h.sum(axis=1, keepdims=True)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        K, D = self.means.shape
        h = self.weights(x)
        v = (x @ self._At).reshape(x.shape[0], K, D) + self.b[None]  # A_k x + b_k
        return (h[:, :, None] * v).sum(1)


def fit_joint_gmm(
    data: TrainingData, n_components: int, reg: float, random_state: int | None, max_iter: int = 200, init: str = "kbins"
) -> GMM:
    """EM on the per-demo ``[x, xdot]`` sequences, from a time-split (``"kbins"``) or a
    k-means++ (``"kmeans++"``, seeded by ``random_state``) start.

    ``reg`` is added to the covariances' diagonals, in squared units of ``data`` (normalized units
    when ``data`` comes from :meth:`TrainingData.normalized`).
    """
    seqs = [np.hstack([x, v]) for x, v in zip(data.trajectories, data.velocities)]
    N = sum(s.shape[0] for s in seqs)
    if N < n_components:
        raise InputError(f"{N} training samples for {n_components} components")
    return GMM(n_components, "full", reg=reg, init=init, max_iter=max_iter, random_state=random_state).fit(seqs)


class GMRDS(Policy):
    """GMR on a GMM of ``[x, xdot]`` (eq. 45), with no stability guarantee.

    The GMM is fitted in the units of :meth:`TrainingData.normalized` (positions relative to
    the target over their RMS distance ``s``, velocities over ``s``), so that EM sees numbers
    near 1 whatever the data's scale; GMR is equivariant to that change of units.

    Args:
        n_components: K.
        reg: covariance regularization in squared data units (mm^2 and (mm/s)^2 on LASA).
        subsample: keep every ``subsample``-th sample of each demo.
        random_state: seed of the GMM fit.

    Attributes (after ``fit``):
        priors_, means_, covariances_: the GMM on ``[x, xdot]`` in data units.
        mixture_: eq. 45 in normalized units; ``scale_``: ``s``.
    """

    def __init__(self, n_components: int = 8, reg: float = 1e-3, subsample: int = 5, random_state: int | None = 0) -> None:
        self.n_components, self.reg = check_count(n_components, "n_components"), check_real(reg, "reg")
        self.subsample, self.random_state = check_count(subsample, "subsample"), random_state

    def _config(self) -> dict[str, Any]:
        return dict(n_components=self.n_components, reg=self.reg, subsample=self.subsample, random_state=self.random_state)

    def _state(self) -> dict[str, np.ndarray]:
        return dict(attractor=self.attractor, priors=self._joint[0], means=self._joint[1], covariances=self._joint[2],
                    scale=np.array(self.scale_))

    def _set_state(self, s: dict[str, np.ndarray]) -> None:
        self._set_mixture(s["priors"], s["means"], s["covariances"], s["attractor"], float(s["scale"]))

    def _set_mixture(self, priors: np.ndarray, means: np.ndarray, covs: np.ndarray, target: np.ndarray, scale: float) -> None:
        """The joint GMM in normalized units (target at 0, positions and velocities over ``scale``)."""
        self._joint = (priors, means, covs)
        self.attractor, self.scale_ = np.asarray(target, float), float(scale)
        self.mixture_ = LinearMixture.from_joint(priors, means, covs)

    @property
    def priors_(self) -> np.ndarray:
        return self._joint[0]

    @property
    def means_(self) -> np.ndarray:
        """Means of ``[x, xdot]`` in data units, (K, 2D)."""
        D = self.attractor.size
        return self._joint[1] * self.scale_ + np.r_[self.attractor, np.zeros(D)]

    @property
    def covariances_(self) -> np.ndarray:
        """Covariances of ``[x, xdot]`` in squared data units, (K, 2D, 2D)."""
        return self._joint[2] * self.scale_ * self.scale_

    def fit(self, demos: Demos | Sequence[Demo], target: np.ndarray | None = None, shift: bool = False) -> GMRDS:
        """Fit the GMM on ``[x, xdot]`` of the demos (see :func:`training_data` for the checks)."""
        data = training_data(demos, target, subsample=self.subsample, shift=shift)
        norm, s = data.normalized()
        gmm = fit_joint_gmm(norm, self.n_components, self.reg * (1.0 / s) ** 2, self.random_state)
        self._set_mixture(gmm.weights_, gmm.means_, gmm.full_covariances_, data.target, s)
        self._mark_fitted()
        return self

    def _velocity(self, x: np.ndarray) -> np.ndarray:
        return self.scale_ * self.mixture_((x - self.attractor) / self.scale_)
