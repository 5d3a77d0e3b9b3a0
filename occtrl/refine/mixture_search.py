"""Reward-weighted search with a mixture of Gaussians that grows when the search finds
several options (the extension of eq. 64 in [14])."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..exceptions import InputError
from ..models.gaussian import log_gaussian, logsumexp, precision_cholesky
from .covariance_update import floor_eigenvalues
from .optimizer import Optimizer
from .weights import pibb_weights


class MixtureSearch(Optimizer):
    """A mixture of K Gaussians in parameter space, updated by reward-weighted EM.

    Each update samples from the mixture; every component is refined by eq. 64 on its own
    samples (responsibilities ``γ_{n,k}`` times the returns normalized among that
    component's samples), and its prior follows the reward mass it earned. A component
    whose weighted samples form two clusters further apart than ``spawn_distance`` times
    their spread, with costlier samples between them, is split in two (the search found
    two options), up to ``max_components``;
    components that meet are merged, and those whose weight falls below ``min_weight``
    are removed.

    Attributes:
        means (K, P), covs (K, P, P), priors (K,): the mixture; ``component_costs`` (K,): the
        best cost each option reached in the last update; ``mean``/``cov`` are those of the
        best option.
    """

    def __init__(
        self,
        mean: np.ndarray,
        cov: np.ndarray | float,
        eliteness: float = 10.0,
        max_components: int = 4,
        spawn_distance: float = 2.0,
        min_weight: float = 0.05,
        **kwargs: Any,
    ) -> None:
        super().__init__(mean, cov, **kwargs)
        if max_components < 1:
            raise InputError("max_components must be >= 1")
        self.eliteness = float(eliteness)
        self.max_components = int(max_components)
        self.spawn_distance = float(spawn_distance)
        self.min_weight = float(min_weight)
        self.means = self.mean[None].copy()
        self.covs = self.cov[None].copy()
        self.priors = np.ones(1)
        self.component_costs = np.full(1, np.inf)

    @property
    def n_components(self) -> int:
        return self.priors.size

    def ask(self) -> np.ndarray:
        ks = self.rng.choice(self.n_components, size=self.n_samples, p=self.priors)
        out = np.empty((self.n_samples, self.dim))
        for k in range(self.n_components):
            idx = np.flatnonzero(ks == k)
            if idx.size:
                L = np.linalg.cholesky(self.covs[k])
                out[idx] = self.means[k] + self.rng.standard_normal((idx.size, self.dim)) @ L.T
        self._asked = (out.copy(), ks)
        return out

    def _log_resp(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pc = precision_cholesky(self.covs, "full")
        lg = log_gaussian(X, self.means, pc, "full") + np.log(self.priors)[None]
        return lg - logsumexp(lg, axis=1)[:, None], lg

    def _update(self, samples: np.ndarray, costs: np.ndarray) -> None:
        log_resp, _ = self._log_resp(samples)
        resp = np.exp(log_resp)  # (N, K)
        asked = getattr(self, "_asked", None)
        if asked is not None and asked[0].shape == samples.shape and np.array_equal(asked[0], samples):
            owner = asked[1]  # each option is refined by the samples it drew
            resp = np.eye(self.n_components)[owner]
        else:  # samples from elsewhere (dropped rollouts, a user's set): by responsibility
            owner = np.argmax(resp, axis=1)
        if self.n_components < self.max_components:
            n_before = self.n_components
            self._maybe_split(samples, owner, costs)
            if self.n_components > n_before:  # re-assign the split component's samples
                resp = np.exp(self._log_resp(samples)[0])
                owner = np.argmax(resp, axis=1)
                resp = np.eye(self.n_components)[owner]
        upd = self.covariance
        gam = np.zeros_like(resp)
        for k in range(self.n_components):
            mine = owner == k
            if mine.sum() < 2:
                continue
            # each option is refined by its own samples' relative returns, so a second
            # option is not starved by the first one's better costs
            r_local = np.zeros_like(costs)
            r_local[mine] = pibb_weights(costs[mine], self.eliteness)
            gam[:, k] = resp[:, k] * r_local
            w = gam[:, k] / gam[:, k].sum()
            eps = samples - self.means[k]
            self.covs[k] = upd(self.covs[k], (w[:, None] * eps).T @ eps)
            self.means[k] = w @ samples
        # priors follow the share of samples each option explains (EM on the sample
        # distribution), so a slightly worse option is kept, not starved; which option is
        # best is judged by cost
        share = resp.sum(axis=0)
        self.priors = 0.5 * self.priors + 0.5 * share / share.sum()
        self.component_costs = np.array([costs[owner == k].min() if np.any(owner == k) else np.inf for k in range(self.n_components)])
        self._merge_duplicates()
        keep = self.priors >= self.min_weight
        keep[np.argmin(self.component_costs)] = True
        self.means, self.covs, self.priors = self.means[keep], self.covs[keep], self.priors[keep]
        self.component_costs = self.component_costs[keep]
        self.priors = self.priors / self.priors.sum()
        k = int(np.argmin(self.component_costs))
        self.mean, self.cov = self.means[k].copy(), self.covs[k].copy()

    def _merge_duplicates(self) -> None:
        """Merge components whose means are within one standard deviation of their summed
        covariance (the same option, found twice)."""
        k = 0
        while k < self.n_components:
            j = k + 1
            while j < self.n_components:
                d = self.means[j] - self.means[k]
                L = np.linalg.cholesky(self.covs[k] + self.covs[j])
                if np.sum(np.linalg.solve(L, d) ** 2) < 1.0:
                    self.priors[k] += self.priors[j]
                    self.component_costs[k] = min(self.component_costs[k], self.component_costs[j])
                    self.component_costs = np.delete(self.component_costs, j)
                    self.means = np.delete(self.means, j, 0)
                    self.covs = np.delete(self.covs, j, 0)
                    self.priors = np.delete(self.priors, j)
                else:
                    j += 1
            k += 1

    def _maybe_split(self, samples: np.ndarray, owner: np.ndarray, costs: np.ndarray) -> None:
        """Split a component whose better half of samples forms two clusters (2-means)
        separated by a valley: the samples between them cost more than either cluster,
        and the clusters are more than ``spawn_distance`` within-cluster standard
        deviations apart along the axis joining them."""
        for k in range(self.n_components):
            mine = np.flatnonzero(owner == k)
            if mine.size < 8:
                continue
            elite = mine[costs[mine] <= np.median(costs[mine])]
            w = np.zeros(samples.shape[0])
            w[elite] = 1.0 / elite.size
            X = samples
            ctr = np.array([X[np.argmax(w)], X[np.argmax(w * np.linalg.norm(X - X[np.argmax(w)], axis=1))]])
            for _ in range(10):
                lab = np.argmin(((X[:, None] - ctr[None]) ** 2).sum(-1), axis=1)
                for j in range(2):
                    wj = w * (lab == j)
                    if wj.sum() > 0:
                        ctr[j] = wj @ X / wj.sum()
            mass = np.array([w[lab == j].sum() for j in range(2)])
            if mass.min() < self.min_weight:
                continue
            sep = np.linalg.norm(ctr[1] - ctr[0])
            u = (ctr[1] - ctr[0]) / max(sep, 1e-300)
            within = sum(w[lab == j] @ ((X[lab == j] - ctr[j]) @ u) ** 2 for j in range(2))
            # hill-valley test on the samples already evaluated: two options only if the
            # samples between the clusters cost more than both clusters
            rel = samples - ctr[0]
            t = rel @ u / max(sep, 1e-300)
            lat = np.linalg.norm(rel - np.outer(rel @ u, u), axis=1)  # distance to the axis
            middle = mine[(t[mine] > 0.3) & (t[mine] < 0.7) & (lat[mine] <= np.median(lat[elite]))]
            if middle.size == 0:
                continue
            c_mid = np.median(costs[middle])
            c_clusters = [np.median(costs[elite][lab[elite] == j]) for j in range(2)]
            if c_mid > max(c_clusters) and sep > self.spawn_distance * max(np.sqrt(within), 1e-12):
                # each child explores around its own cluster (within-cluster covariance x 2)
                covs = []
                for j in range(2):
                    wj = w * (lab == j)
                    e = X - ctr[j]
                    covs.append(floor_eigenvalues(2.0 * (wj[:, None] * e).T @ e / wj.sum(), self.covariance.floor))
                self.means[k], self.covs[k] = ctr[0], covs[0]
                self.means = np.vstack([self.means, ctr[1]])
                self.covs = np.concatenate([self.covs, covs[1][None]])
                p = self.priors[k]
                self.priors[k] = p * mass[0]
                self.priors = np.append(self.priors, p * mass[1])
                self.component_costs = np.append(self.component_costs, self.component_costs[k])
                return

    def get_state(self) -> dict[str, Any]:
        s = super().get_state()
        s.update(means=self.means.copy(), covs=self.covs.copy(), priors=self.priors.copy(), component_costs=self.component_costs.copy())
        return s

    def set_state(self, state: dict[str, Any]) -> None:
        super().set_state(state)
        self.means = np.array(state["means"], dtype=float)
        self.covs = np.array(state["covs"], dtype=float)
        self.priors = np.array(state["priors"], dtype=float)
        self.component_costs = np.array(state["component_costs"], dtype=float)
