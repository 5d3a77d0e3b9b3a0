"""A Gaussian over whole trajectories (chapter section 3.6, eq. 25-26).

Each of M demonstrations, resampled to T steps, becomes one datapoint
``xi_m = [x_1; ...; x_T]`` of dimension D T. With M << D T the sample covariance is
rank-deficient; it is regularized through its eigendecomposition (eq. 25: eigenvalues
floored at ``min_eigenvalue``, optionally keeping only the leading ``n_eig`` components)
and/or a Tikhonov term ``beta^-1 I``. New trajectories are sampled with eq. 26 and
conditioned on via-points with Gaussian conditioning (eq. 14-16).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from .._validation import check_count, check_dims, check_magnitude, check_real, check_spread, finite_array
from ..exceptions import InputError
from ..reference import DEFAULT_REG, Reference
from .base import Model
from .gaussian import condition_gaussian
from .init import as_rng
from .sequences import as_sequences


class TrajectoryGaussian(Model):
    """``N(mu_xi, Sigma_xi)`` over trajectories of T steps in D dimensions.

    Args:
        min_eigenvalue: floor of the covariance eigenvalues (eq. 25), in squared units of
            the data; also the variance given to the discarded directions when ``n_eig``
            is set. Must be > 0 for conditioning and precisions.
        n_eig: keep only the ``n_eig`` largest eigencomponents (None: all).
        reg: Tikhonov term ``beta^-1`` added to the diagonal, squared units.
        random_state: seed or Generator for :meth:`sample`.

    Attributes (after ``fit``):
        mean_: (T, D); covariance_: (D T, D T); eigenvalues_ (D T,) and eigenvectors_
        (D T, D T) of the regularized covariance (descending).
    """

    def __init__(
        self,
        min_eigenvalue: float = 1e-6,
        n_eig: int | None = None,
        reg: float = 0.0,
        random_state: int | np.random.Generator | None = None,
    ) -> None:
        self.min_eigenvalue = check_real(min_eigenvalue, "min_eigenvalue", strict=True, unit="squared data units")
        self.n_eig = None if n_eig is None else check_count(n_eig, "n_eig")
        self.reg = check_real(reg, "reg")
        self.random_state = random_state

    def fit(self, demos: Any) -> TrajectoryGaussian:
        """Fit on M demonstrations of equal length, (T, D) each (resample them first, e.g.
        ``Demos.resample(T)``), or an array (M, T, D)."""
        if isinstance(demos, np.ndarray) and demos.ndim == 3:
            demos = list(demos)
        seqs = as_sequences(demos, name="demos")
        T, D = seqs[0].shape
        for m, s in enumerate(seqs):
            if s.shape[0] != T:
                raise InputError(f"demos: demo {m} has {s.shape[0]} steps but demo 0 has {T}; resample them to a common T")
        Xi = np.stack([s.reshape(-1) for s in seqs])  # (M, D T): xi_m = [x_1; ...; x_T]
        check_spread(Xi, "TrajectoryGaussian.fit: demos")
        mu = Xi.mean(axis=0)
        diff = Xi - mu
        # eigendecomposition through the M x (D T) data (thin SVD): rank <= M - 1
        _, sv, Vt = np.linalg.svd(diff, full_matrices=False)
        lam = sv**2 / max(len(seqs) - 1, 1)
        n = D * T
        keep = lam.size if self.n_eig is None else min(self.n_eig, lam.size)
        V = Vt[:keep].T
        # eq. 25: eigenvalues floored at min_eigenvalue, the orthogonal complement at the floor
        lam_t = np.maximum(lam[:keep], self.min_eigenvalue)
        cov = (V * (lam_t - self.min_eigenvalue)) @ V.T + (self.min_eigenvalue + self.reg) * np.eye(n)
        self.mean_ = mu.reshape(T, D)
        self._set_cov(cov)
        self._mark_fitted()
        return self

    def _set_cov(self, cov: np.ndarray) -> None:
        cov = 0.5 * (cov + cov.T)
        w, V = np.linalg.eigh(cov)
        order = np.argsort(w)[::-1]
        self.covariance_ = cov
        self.eigenvalues_ = np.maximum(w[order], 0.0)
        self.eigenvectors_ = V[:, order]

    @property
    def T(self) -> int:
        """Number of steps."""
        return self.mean_.shape[0]

    @property
    def D(self) -> int:
        """Dimension of each step."""
        return self.mean_.shape[1]

    def sample(self, n: int, random_state: int | np.random.Generator | None = None) -> np.ndarray:
        """Trajectories ``xi = mu + V D^1/2 N(0, I)`` (eq. 26), shape (n, T, D)."""
        self._check_fitted()
        rng = as_rng(self.random_state if random_state is None else random_state)
        n = check_count(n, "n")
        z = rng.standard_normal((n, self.eigenvalues_.size))
        xi = self.mean_.reshape(-1) + (z * np.sqrt(self.eigenvalues_)) @ self.eigenvectors_.T
        return xi.reshape(n, self.T, self.D)

    def condition(
        self,
        points: Mapping[int, Any],
        dims: Any = None,
    ) -> TrajectoryGaussian:
        """The trajectory distribution passing through via-points (eq. 14-16).

        Args:
            points: ``{step: value}`` with value of shape (len(dims),); negative steps count
                from the end (e.g. ``{0: start, -1: goal}``).
            dims: the dimensions the values give (default: all D).

        Returns:
            a new :class:`TrajectoryGaussian` whose mean passes through the points and whose
            covariance vanishes there (up to ``min_eigenvalue``-level terms).
        """
        self._check_fitted()
        d = np.arange(self.D) if dims is None else check_dims(dims, self.D, "dims")
        if not points:
            raise InputError("condition: no via-point given")
        idx, vals = [], []
        for step, value in points.items():
            t = int(step) + self.T if int(step) < 0 else int(step)
            if not 0 <= t < self.T:
                raise InputError(f"condition: step {step} outside the horizon T={self.T}")
            v = np.atleast_1d(finite_array(value, f"via-point at step {step}"))
            check_magnitude(v, f"via-point at step {step}")
            if v.shape != (d.size,):
                raise InputError(f"condition: value at step {step} has shape {v.shape}, expected ({d.size},)")
            idx.append(t * self.D + d)
            vals.append(v)
        i_dims = np.concatenate(idx)
        if np.unique(i_dims).size != i_dims.size:
            raise InputError("condition: the same step is given twice")
        o_dims = np.setdiff1d(np.arange(self.T * self.D), i_dims)
        mu = self.mean_.reshape(-1)
        mu_o, sig_o, _ = condition_gaussian(mu[None], self.covariance_[None], np.concatenate(vals)[None], i_dims, o_dims)
        new_mu = mu.copy()
        new_mu[i_dims] = np.concatenate(vals)
        new_mu[o_dims] = mu_o[0, 0]
        cov = np.zeros_like(self.covariance_)
        cov[np.ix_(o_dims, o_dims)] = sig_o[0]
        cov[i_dims, i_dims] = self.min_eigenvalue  # a pinned point keeps the floor variance
        out = TrajectoryGaussian(self.min_eigenvalue, self.n_eig, self.reg, self.random_state)
        out.mean_ = new_mu.reshape(self.T, self.D)
        out._set_cov(cov)
        out._mark_fitted()
        return out

    def step_covariances(self) -> np.ndarray:
        """Per-step covariance blocks, shape (T, D, D)."""
        self._check_fitted()
        idx = np.arange(self.T * self.D).reshape(self.T, self.D)
        return self.covariance_[idx[:, :, None], idx[:, None, :]]

    def reference(self, T: int | None = None, *, dt: float | None = None, reg: float = DEFAULT_REG) -> Reference:
        """Reference with the mean trajectory and the per-step precisions (marginal blocks).

        Args:
            T: number of steps; the model is over exactly ``self.T`` steps (resample the
                demonstrations for another horizon), so another value is an error.
            dt: time step in s stored on the Reference.
            reg: added to the covariances before inversion, squared units of the data.
        """
        self._check_fitted()
        if T is not None and check_count(T, "T") != self.T:
            raise InputError(f"reference: the model is over T={self.T} steps, got T={T} (refit on demos resampled to T steps)")
        return Reference.from_covariances(self.mean_, self.step_covariances(), reg=reg, dt=dt)

    # ------------------------------------------------------------------ Model hooks
    def _config(self) -> dict[str, Any]:
        rs = self.random_state if isinstance(self.random_state, (int, type(None))) else None
        return {"min_eigenvalue": self.min_eigenvalue, "n_eig": self.n_eig, "reg": self.reg, "random_state": rs}

    def _size(self) -> str:
        return f"T={self.T}, D={self.D} ({self.T * self.D}-D Gaussian)"

    def _state(self) -> dict[str, np.ndarray]:
        return {"mean": self.mean_, "covariance": self.covariance_}

    def _set_state(self, state: dict[str, np.ndarray]) -> None:
        self.mean_ = state["mean"]
        self._set_cov(state["covariance"])
