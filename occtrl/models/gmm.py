"""Gaussian mixture model fitted by EM (chapter section 3.4), with GMR and a Reference.

The E-step works on log-densities from Cholesky factors of the precisions
(:mod:`occtrl.models.gaussian`, the shared implementation of the covariance types of
Fig. 5), so responsibilities never underflow. Components that empty out or collapse on a
single point are re-seeded (with a :class:`~occtrl.exceptions.DegenerateDataWarning`)
instead of producing NaN.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .._validation import as_array, check_count, check_dims, check_magnitude, check_real
from ..exceptions import InputError
from ..reference import DEFAULT_REG, Reference
from .em import VARIANCE_FLOOR, EMModel
from .gaussian import check_covariance_type, covariance_factors, estimate_covariances, log_gaussian, logsumexp, to_full
from .gmr import ConditionalMixture, check_priors, gmr
from .init import as_rng
from .mixture import (
    COLLAPSED,
    EMPTY_MASS,
    check_init,
    given_responsibilities,
    hard_responsibilities,
    init_config,
    initial_responsibilities,
    nearest,
    reseed,
    warn_degenerate_input,
)
from .sequences import as_sequences


class GMM(EMModel):
    """Gaussian mixture model ``p(x) = sum_k pi_k N(x | mu_k, Sigma_k)`` fitted by EM.

    Args:
        n_components: number of Gaussians K (an integer >= 1).
        covariance_type: ``"full"``, ``"diag"``, ``"spherical"`` or ``"tied"`` (Fig. 5).
        reg: added to the diagonal of every covariance at every M-step, in squared units of
            the data (as scikit-learn's ``reg_covar``); keeps covariances positive definite
            on degenerate data (e.g. a constant dimension gets variance ``reg``). EM is
            monotone in the log-likelihood for ``reg = 0``; a ``reg`` comparable to a
            component's variance can lower it slightly from one iteration to the next.
        init: ``"kmeans++"`` (k-means++ seeds, then each sample assigned to its nearest
            seed), ``"kbins"`` (each demonstration cut into K equal time segments; needs
            ``lengths`` or a list of sequences), ``"random"`` (random responsibilities), or
            user-given parameters: a mapping with ``"means"`` (K, D) and optionally
            ``"weights"`` (K,) and ``"covariances"`` (native shape of
            ``covariance_type``; used as given, without ``reg``), or with ``"resp"``
            (N, K) responsibilities from which the first M-step starts. A bare (K, D) array
            is read as means.
        max_iter, tol: EM stopping, the rule of :mod:`occtrl.models.em` (at most
            ``max_iter`` M-steps; stop when the log-likelihood changes by at most ``tol``
            relative to it; 0 disables).
        random_state: seed (int) or ``numpy.random.Generator`` for the initialization and
            for :meth:`sample`; the same seed gives identical results.
        verbose: show a progress line of the EM iterations on stderr.

    Attributes (after ``fit``):
        weights_: mixing weights pi_k, shape (K,).
        means_: shape (K, D).
        covariances_: native shape of ``covariance_type`` (see :mod:`~occtrl.models.gaussian`).
        full_covariances_: the covariances as (K, D, D) matrices.
        precisions_cholesky_: upper Cholesky factors of the precisions, native shape.
        log_likelihood_history_: total log-likelihood of the training data after 0, 1, ...,
            ``n_iter_`` iterations (entry 0 is the initialization).
        n_iter_: number of M-steps run; converged_: whether ``tol`` was met.
        n_reseeded_: number of component re-seedings during the fit.
    """

    def __init__(
        self,
        n_components: int = 1,
        covariance_type: str = "full",
        reg: float = 1e-6,
        init: str | Mapping[str, Any] | np.ndarray = "kmeans++",
        max_iter: int = 100,
        tol: float = 1e-6,
        random_state: int | np.random.Generator | None = None,
        verbose: bool = False,
    ) -> None:
        self.n_components = check_count(n_components, "n_components")
        self.covariance_type = check_covariance_type(covariance_type)
        self.reg = check_real(reg, "reg", unit="squared data units")
        self.init = check_init(init)
        self._set_em_settings(max_iter, tol, random_state, verbose)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_params(
        cls,
        weights: np.ndarray,
        means: np.ndarray,
        covariances: np.ndarray,
        covariance_type: str = "full",
        reg: float = 1e-6,
        data_range: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> GMM:
        """A fitted GMM from given parameters (e.g. the world-frame mixture of a TP-GMM).

        Args:
            weights: (K,), non-negative, normalized here.
            means: (K, D).
            covariances: native shape of ``covariance_type``, positive definite.
            data_range: ``(min (D,), max (D,))`` of the data the parameters describe, used
                by ``reference(T)`` (default: unknown, then give ``x_in``).

        Raises:
            InputError: wrong shapes, non-finite values, negative weights, or a covariance
                that is not positive definite (the component is named).
        """
        means = as_array(means, "means", ndim=2)
        K, D = means.shape
        gmm = cls(n_components=K, covariance_type=covariance_type, reg=reg)
        w, mu, cov = gmm._check_params(weights, means, covariances, D)
        _check_positive_definite(cov, gmm.covariance_type)
        gmm._set_params(w, mu, cov)
        gmm.n_features_ = D
        lo, hi = (np.full(D, np.nan), np.full(D, np.nan)) if data_range is None else data_range
        gmm.data_min_, gmm.data_max_ = as_array(lo, "data_range min"), as_array(hi, "data_range max")
        gmm.log_likelihood_history_ = []
        gmm.n_iter_, gmm.converged_, gmm.n_reseeded_ = 0, False, 0
        gmm._mark_fitted()
        return gmm

    def _check_params(self, weights: Any, means: Any, covariances: Any, D: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        K = self.n_components
        means = as_array(means, "init means", ndim=2)
        if means.shape != (K, D):
            raise InputError(f"init means: expected shape {(K, D)}, got {means.shape}")
        w = np.full(K, 1.0 / K) if weights is None else as_array(weights, "init weights", ndim=1)
        if w.shape != (K,) or (w < 0).any() or not np.isfinite(w).all() or w.sum() <= 0:
            raise InputError(f"init weights: expected {K} non-negative values, got {np.shape(weights)}")
        shapes = {"full": (K, D, D), "diag": (K, D), "spherical": (K,), "tied": (D, D)}
        cov = as_array(covariances, "init covariances")
        if cov.shape != shapes[self.covariance_type]:
            raise InputError(
                f"init covariances: expected shape {shapes[self.covariance_type]} for covariance_type={self.covariance_type!r}, got {cov.shape}"
            )
        if not (np.isfinite(means).all() and np.isfinite(cov).all()):
            raise InputError("init parameters contain non-finite values")
        return w / w.sum(), means, cov

    def _set_params(self, weights: np.ndarray, means: np.ndarray, cov: np.ndarray, floor: float = 0.0) -> None:
        """Store parameters; during a fit, ``floor`` keeps the covariances positive definite."""
        self.weights_ = weights
        self.means_ = means
        self.covariances_, self.precisions_cholesky_ = covariance_factors(cov, self.covariance_type, floor)

    # ------------------------------------------------------------------ EM steps
    def _m_step(self, X: np.ndarray, resp: np.ndarray, reg: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        nk = resp.sum(axis=0) + 10 * np.finfo(float).eps  # keeps empty components finite
        means = resp.T @ X / nk[:, None]
        cov = estimate_covariances(X, resp, nk, means, self.covariance_type, reg)
        return nk / nk.sum(), means, cov

    def _log_prob(self, X: np.ndarray) -> np.ndarray:
        """``log pi_k + log N(x_n | mu_k, Sigma_k)``, shape (N, K)."""
        lp = log_gaussian(X, self.means_, self.precisions_cholesky_, self.covariance_type)
        with np.errstate(divide="ignore"):
            lp += np.log(self.weights_)[None]
        return lp

    def _e_step(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-sample log-likelihood (N,) and responsibilities (N, K)."""
        return normalized_log_prob(self._log_prob(X))

    def _em_n_components(self) -> int:
        return self.n_components

    def _em_initialize(self, X: np.ndarray, lengths: list[int], rng: np.random.Generator) -> None:
        K, (N, D) = self.n_components, X.shape
        self._data_var = float(X.var(axis=0).sum()) + np.finfo(float).tiny
        init = self.init
        if isinstance(init, str):
            self._set_params(*self._m_step(X, initial_responsibilities(X, K, init, lengths, rng), self._fit_reg), floor=VARIANCE_FLOOR)
            return
        if not isinstance(init, Mapping):
            init = {"means": init}
        if "resp" in init:
            self._set_params(*self._m_step(X, given_responsibilities(init["resp"], N, K), self._fit_reg), floor=VARIANCE_FLOOR)
            return
        if "means" not in init:
            raise InputError("init: given parameters need at least 'means'")
        means = as_array(init["means"], "init means", ndim=2)
        if means.shape != (K, D):
            raise InputError(f"init means: expected shape {(K, D)}, got {means.shape} (data have D={D})")
        means = self._to_fit_means(means)
        cov = init.get("covariances")
        if cov is None:  # covariances of the nearest-mean partition
            resp = hard_responsibilities(nearest(X, means), K)
            cov = estimate_covariances(X, resp, resp.sum(0) + 10 * np.finfo(float).eps, means, self.covariance_type, self._fit_reg)
        else:
            cov = self._to_fit_cov(as_array(cov, "init covariances"))
        self._set_params(*self._check_params(init.get("weights"), means, cov, D), floor=VARIANCE_FLOOR)

    def _em_e_step(self, X: np.ndarray, lengths: list[int]) -> tuple[float, Any]:
        ll, resp = self._e_step(X)
        return float(ll.sum()), (resp, ll)

    def _em_m_step(self, X: np.ndarray, lengths: list[int], stats: Any) -> None:
        self._set_params(*self._m_step(X, stats[0], self._fit_reg), floor=VARIANCE_FLOOR)

    def _em_reseed(self, X: np.ndarray, lengths: list[int], stats: Any) -> int:
        """Re-seed empty or collapsed components at the worst-explained samples.

        A component is empty when it holds less than :data:`EMPTY_MASS` samples of
        responsibility, collapsed when its covariance (without ``reg``) has shrunk to a
        point (trace below :data:`COLLAPSED` times the data's total variance).
        """
        resp, ll = stats
        K, D = self.n_components, X.shape[1]
        full = to_full(self.covariances_, self.covariance_type, K, D)
        spread = np.trace(full, axis1=1, axis2=2) - D * self._fit_reg
        empty = resp.sum(axis=0) < min(EMPTY_MASS, X.shape[0] / K)
        collapsed = spread <= COLLAPSED * self._data_var
        if self.covariance_type == "tied":  # one shared covariance: only emptiness applies
            collapsed[:] = False
        bad = np.flatnonzero(empty | collapsed)
        if bad.size:
            params = reseed(self.weights_, self.means_, self.covariances_, X, resp, ll, bad, self.covariance_type == "tied")
            self._set_params(*params, floor=VARIANCE_FLOOR)
        return int(bad.size)

    def _em_restore(self, center: np.ndarray, scale: float) -> None:
        self._set_params(self.weights_, self.means_ * scale + center, self.covariances_ * scale**2)

    def fit(self, X: Any, lengths: Sequence[int] | None = None) -> GMM:
        """Fit by EM.

        Args:
            X: data (N, D), or a list of per-demonstration arrays (T_m, D).
            lengths: with an array ``X``, the lengths of its consecutive demonstrations
                (used by ``init="kbins"``).

        Returns:
            self.

        Raises:
            InputError: non-finite data (the message names the sequence and sample), fewer
                samples than components, inconsistent init parameters, data spread beyond
                the float64 range of their squares (see :mod:`occtrl.models.em`).
        """
        seqs = as_sequences(X, lengths, name="X")
        X = np.vstack(seqs) if len(seqs) > 1 else seqs[0]
        N, D = X.shape
        if N < self.n_components:
            raise InputError(f"X: {N} samples for {self.n_components} components")
        warn_degenerate_input(X, self.n_components, self.reg)
        self._run_em(X, [s.shape[0] for s in seqs])
        self.n_features_ = D
        self.data_min_, self.data_max_ = X.min(axis=0), X.max(axis=0)
        self._mark_fitted()
        return self

    # ------------------------------------------------------------------ evaluation
    _nan_state = ("data_min", "data_max")  # unknown after from_params without data_range

    def _check_X(self, X: Any, name: str = "X") -> np.ndarray:
        self._check_fitted()
        seqs = as_sequences(X, name=name)
        X = np.vstack(seqs) if len(seqs) > 1 else seqs[0]
        D = self.means_.shape[1]
        if X.shape[1] != D:
            raise InputError(f"{name}: has D={X.shape[1]} but the model was fitted on D={D}")
        check_magnitude(X, name)  # squared distances to the means must stay finite
        return X

    def score_samples(self, X: Any) -> np.ndarray:
        """Log-likelihood ``log p(x_n)`` of each sample, shape (N,)."""
        return logsumexp(self._log_prob(self._check_X(X)), axis=1)

    def score(self, X: Any) -> float:
        """Total log-likelihood ``sum_n log p(x_n)`` (scikit-learn's ``score`` is the mean)."""
        return float(self.score_samples(X).sum())

    def predict_proba(self, X: Any) -> np.ndarray:
        """Responsibilities ``p(k | x_n)``, shape (N, K); rows sum to one."""
        return self._e_step(self._check_X(X))[1]

    def predict(self, X: Any) -> np.ndarray:
        """Most responsible component of each sample, shape (N,)."""
        return np.argmax(self._log_prob(self._check_X(X)), axis=1)

    def sample(
        self, n: int, random_state: int | np.random.Generator | None = None, return_labels: bool = False
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Draw ``n`` samples, shape (n, D) (and their components (n,) when asked).

        ``random_state`` defaults to the model's, so repeated calls with an int seed repeat.
        """
        self._check_fitted()
        n = check_count(n, "n")
        rng = as_rng(self.random_state if random_state is None else random_state)
        K, D = self.means_.shape
        labels = rng.choice(K, size=n, p=self.weights_)
        L = np.linalg.cholesky(self.full_covariances_)
        z = rng.standard_normal((n, D))
        X = self.means_[labels] + np.einsum("nij,nj->ni", L[labels], z)
        return (X, labels) if return_labels else X

    def n_parameters(self) -> int:
        """Number of free parameters (weights, means, covariances)."""
        K, D = self.means_.shape
        cov = {"full": K * D * (D + 1) // 2, "diag": K * D, "spherical": K, "tied": D * (D + 1) // 2}
        return cov[self.covariance_type] + K * D + K - 1

    def bic(self, X: Any) -> float:
        """Bayesian information criterion ``-2 log L + p log N`` (lower is better)."""
        X = self._check_X(X)
        return -2 * self.score(X) + self.n_parameters() * np.log(X.shape[0])

    def aic(self, X: Any) -> float:
        """Akaike information criterion ``-2 log L + 2 p`` (lower is better)."""
        return -2 * self.score(X) + 2 * self.n_parameters()

    # ------------------------------------------------------------------ GMR
    @property
    def full_covariances_(self) -> np.ndarray:
        """Covariances expanded to (K, D, D) whatever ``covariance_type``."""
        self._check_fitted()
        K, D = self.means_.shape
        return to_full(self.covariances_, self.covariance_type, K, D)

    def regress(
        self,
        x_in: Any,
        in_dims: Sequence[int] | np.ndarray,
        out_dims: Sequence[int] | np.ndarray | None = None,
        *,
        priors: np.ndarray | None = None,
        multimodal: bool = False,
    ) -> tuple[np.ndarray, np.ndarray] | tuple[np.ndarray, np.ndarray, ConditionalMixture]:
        """Gaussian mixture regression ``p(x_O | x_I)`` (eq. 14-19).

        The same signature as :meth:`occtrl.models.markov_model.MarkovModel.regress`.

        Args:
            x_in: queries, shape (N, I) ((N,) when I = 1).
            in_dims: the I input dimensions; out_dims: the O outputs (default: all others).
                Both can change at every call.
            priors: component weights (K,) or one row per query (N, K) (default:
                ``weights_``).
            multimodal: also return the :class:`ConditionalMixture` (eq. 14-17).

        Returns:
            ``(mean (N, O), cov (N, O, O))`` (eq. 18-19) [, ConditionalMixture].
        """
        self._check_fitted()
        i_dims, o_dims = regression_dims(in_dims, out_dims, self.means_.shape[1])
        w = self.weights_ if priors is None else check_priors(priors, self.n_components)
        return gmr(w, self.means_, self.full_covariances_, x_in, i_dims, o_dims, multimodal)

    def reference(
        self,
        T: int | None = None,
        *,
        dt: float | None = None,
        x_in: Any = None,
        in_dims: Sequence[int] | np.ndarray = (0,),
        out_dims: Sequence[int] | np.ndarray | None = None,
        reg: float = DEFAULT_REG,
    ) -> Reference:
        """A :class:`~occtrl.reference.Reference` from GMR over an input (typically time).

        Either ``T`` queries evenly spread over the training range of the (single) input
        dimension, or the given queries ``x_in`` (T, I) (then ``T``, if given, must match).

        Args:
            T: number of steps.
            dt: time step in s stored in the Reference (default: the query spacing for
                ``T`` evenly spread queries, else None).
            x_in: explicit queries.
            in_dims, out_dims: conditioning and output dimensions (see :meth:`regress`).
            reg: added to the GMR covariances before inversion into precisions, in squared
                units of the outputs.

        Returns:
            ``Reference(mu (T, O), Q (T, O, O), cov (T, O, O))``.
        """
        self._check_fitted()
        i_dims = check_dims(in_dims, self.means_.shape[1], "in_dims")
        x_in, dt = reference_queries(T, dt, x_in, i_dims, self.data_min_, self.data_max_)
        mean, cov = self.regress(x_in, i_dims, out_dims)
        return Reference.from_covariances(mean, cov, reg=reg, dt=dt)

    # ------------------------------------------------------------------ Model hooks
    def _config(self) -> dict[str, Any]:
        return {
            "n_components": self.n_components,
            "covariance_type": self.covariance_type,
            "reg": self.reg,
            "init": init_config(self.init),
            **self._em_settings_config(),
        }

    def _size(self) -> str:
        K, D = self.means_.shape
        return f"K={K}, D={D}, {self.n_parameters()} parameters"

    def _state(self) -> dict[str, np.ndarray]:
        D = self.means_.shape[1]
        return {
            "weights": self.weights_,
            "means": self.means_,
            "covariances": self.covariances_,
            "data_min": getattr(self, "data_min_", np.full(D, np.nan)),
            "data_max": getattr(self, "data_max_", np.full(D, np.nan)),
            **self._em_state(),
        }

    def _set_state(self, state: dict[str, np.ndarray]) -> None:
        self._set_params(state["weights"], state["means"], state["covariances"])
        self._set_em_state(state)
        self.n_features_ = self.means_.shape[1]
        self.data_min_, self.data_max_ = state["data_min"], state["data_max"]


def normalized_log_prob(lp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-row log-sum-exp (N,) and the normalized rows (N, K) of log-weights ``lp``,
    sharing one exponential (the E-step's largest cost); rows of ``-inf`` give ``-inf`` and
    uniform rows, never NaN."""
    m = lp.max(axis=1, keepdims=True)
    m[~np.isfinite(m)] = 0.0
    e = np.exp(lp - m)
    s = e.sum(axis=1, keepdims=True)
    with np.errstate(divide="ignore"):
        ll = (np.log(s) + m)[:, 0]
    zero = s[:, 0] == 0
    if zero.any():
        e[zero], s[zero] = 1.0, e.shape[1]
    return ll, e / s


def _check_positive_definite(cov: np.ndarray, covariance_type: str) -> None:
    """Raise naming the first component whose covariance is not positive definite."""
    if covariance_type in ("diag", "spherical"):
        bad = np.argwhere(~(cov > 0))
        if bad.size:
            raise InputError(f"covariances: component {int(bad[0][0])} has a non-positive variance ({cov[tuple(bad[0])]:.3g})")
        return
    C = cov[None] if covariance_type == "tied" else cov
    for k in range(C.shape[0]):
        try:
            np.linalg.cholesky(0.5 * (C[k] + C[k].T))
        except np.linalg.LinAlgError:
            w = np.linalg.eigvalsh(0.5 * (C[k] + C[k].T)).min()
            raise InputError(f"covariances: component {k} is not positive definite (min eigenvalue {w:.3g})") from None
        if np.abs(C[k] - C[k].T).max() > 1e-8 * max(1.0, np.abs(C[k]).max()):
            raise InputError(f"covariances: component {k} is not symmetric")


def regression_dims(in_dims: Any, out_dims: Any, D: int) -> tuple[np.ndarray, np.ndarray]:
    """Validated input and output dimensions (outputs default: every other dimension)."""
    i_dims = check_dims(in_dims, D, "in_dims")
    o_dims = np.setdiff1d(np.arange(D), i_dims) if out_dims is None else check_dims(out_dims, D, "out_dims")
    if o_dims.size == 0:
        raise InputError(f"in_dims {i_dims.tolist()} leave no output dimension (D={D})")
    return i_dims, o_dims


def reference_queries(
    T: Any, dt: Any, x_in: Any, i_dims: np.ndarray, data_min: np.ndarray, data_max: np.ndarray
) -> tuple[Any, float | None]:
    """Queries of ``reference(T, x_in=...)`` and their time step: the given ``x_in``, or
    ``T`` points evenly spread over the training range of the single input dimension."""
    if x_in is None:
        if T is None:
            raise InputError("reference: give T (steps over the training range of the input) or x_in")
        T = check_count(T, "T")
        if i_dims.size != 1:
            raise InputError("reference(T) needs a single input dimension; give x_in otherwise")
        lo, hi = data_min[i_dims[0]], data_max[i_dims[0]]
        if not (np.isfinite(lo) and np.isfinite(hi)):
            raise InputError("reference(T): the input range is unknown for this model; give x_in")
        if dt is None and T > 1 and hi > lo:
            dt = float((hi - lo) / (T - 1))
        return np.linspace(lo, hi, T), dt
    n = np.shape(x_in)[0] if np.ndim(x_in) else 1
    if T is not None and check_count(T, "T") != n:
        raise InputError(f"reference: T={T} but x_in has {n} queries")
    return x_in, dt
