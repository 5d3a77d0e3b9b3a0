"""Gaussian mixture model fitted by EM (chapter section 3.4), with GMR and a Reference.

The E-step works on log-densities from Cholesky factors of the precisions
(:mod:`occtrl.models.gaussian`, the shared implementation of the covariance types of
Fig. 5), so responsibilities never underflow. Components that empty out or collapse on a
single point are re-seeded (with a :class:`~occtrl.exceptions.DegenerateDataWarning`)
instead of producing NaN.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .._validation import as_array, check_dims
from ..exceptions import ConvergenceWarning, DegenerateDataWarning, InputError
from ..progress import Progress, stage
from ..reference import DEFAULT_REG, Reference
from .base import Model
from .gaussian import (
    check_covariance_type,
    estimate_covariances,
    log_gaussian,
    logsumexp,
    precision_cholesky,
    to_full,
)
from .gmr import ConditionalMixture, gmr
from .init import as_rng, kbins_labels, kmeans_plus_plus
from .sequences import as_sequences

INIT_METHODS = ("kmeans++", "kbins", "random")

#: Responsibility mass (in samples) below which a component counts as empty.
EMPTY_MASS = 1.0


def _hard_resp(labels: np.ndarray, K: int) -> np.ndarray:
    resp = np.zeros((labels.size, K))
    resp[np.arange(labels.size), labels] = 1.0
    return resp



def set_em_settings(
    model: Any,
    n_components: int,
    covariance_type: str,
    reg: float,
    init: Any,
    max_iter: int,
    tol: float,
    random_state: Any,
    verbose: bool,
) -> None:
    """Validate and store the EM settings shared by :class:`GMM` and :class:`TPGMM`."""
    if int(n_components) < 1:
        raise InputError(f"n_components must be >= 1, got {n_components}")
    if not (np.isfinite(reg) and reg >= 0):
        raise InputError(f"reg must be finite and >= 0 (squared data units), got {reg}")
    if int(max_iter) < 0:
        raise InputError(f"max_iter must be >= 0, got {max_iter}")
    if not tol >= 0:
        raise InputError(f"tol must be >= 0, got {tol}")
    if isinstance(init, str) and init not in INIT_METHODS:
        raise InputError(f"init must be one of {INIT_METHODS} or given parameters, got {init!r}")
    model.n_components = int(n_components)
    model.covariance_type = check_covariance_type(covariance_type)
    model.reg = float(reg)
    model.init = init
    model.max_iter = int(max_iter)
    model.tol = float(tol)
    model.random_state = random_state
    model.verbose = bool(verbose)


class GMM(Model):
    """Gaussian mixture model ``p(x) = sum_k pi_k N(x | mu_k, Sigma_k)`` fitted by EM.

    Args:
        n_components: number of Gaussians K.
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
        max_iter: maximum number of EM iterations (M-steps).
        tol: stop when the total log-likelihood changes by less than ``tol`` times its
            magnitude (relative tolerance).
        random_state: seed (int) or ``numpy.random.Generator`` for the initialization and
            for :meth:`sample`; the same seed gives identical results.
        verbose: show a progress line of the EM iterations on stderr.

    Attributes (after ``fit``):
        weights_: mixing weights pi_k, shape (K,).
        means_: shape (K, D).
        covariances_: native shape of ``covariance_type`` (see :mod:`~occtrl.models.gaussian`).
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
        set_em_settings(self, n_components, covariance_type, reg, init, max_iter, tol, random_state, verbose)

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
            covariances: native shape of ``covariance_type``.
            data_range: ``(min (D,), max (D,))`` of the data the parameters describe, used
                by ``reference(T=...)`` (default: unknown, then give ``x_in``).
        """
        means = as_array(means, "means", ndim=2)
        K, D = means.shape
        gmm = cls(n_components=K, covariance_type=covariance_type, reg=reg)
        gmm._set_params(*gmm._check_params(weights, means, covariances, D))
        gmm.n_features_ = D
        lo, hi = (np.full(D, np.nan), np.full(D, np.nan)) if data_range is None else data_range
        gmm.data_min_, gmm.data_max_ = as_array(lo, "data_range min"), as_array(hi, "data_range max")
        gmm.log_likelihood_history_ = []
        gmm.n_iter_, gmm.converged_, gmm.n_reseeded_ = 0, False, 0
        gmm._mark_fitted()
        return gmm

    def _check_params(
        self, weights: Any, means: Any, covariances: Any, D: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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
                f"init covariances: expected shape {shapes[self.covariance_type]} for "
                f"covariance_type={self.covariance_type!r}, got {cov.shape}"
            )
        if not (np.isfinite(means).all() and np.isfinite(cov).all()):
            raise InputError("init parameters contain non-finite values")
        return w / w.sum(), means, cov

    def _set_params(self, weights: np.ndarray, means: np.ndarray, cov: np.ndarray) -> None:
        self.weights_ = weights
        self.means_ = means
        self.covariances_ = cov
        self.precisions_cholesky_ = precision_cholesky(cov, self.covariance_type)

    # ------------------------------------------------------------------ EM
    def _m_step(self, X: np.ndarray, resp: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        nk = resp.sum(axis=0) + 10 * np.finfo(float).eps  # keeps empty components finite
        means = resp.T @ X / nk[:, None]
        cov = estimate_covariances(X, resp, nk, means, self.covariance_type, self.reg)
        return nk / nk.sum(), means, cov

    def _log_prob(self, X: np.ndarray) -> np.ndarray:
        """``log pi_k + log N(x_n | mu_k, Sigma_k)``, shape (N, K)."""
        lp = log_gaussian(X, self.means_, self.precisions_cholesky_, self.covariance_type)
        with np.errstate(divide="ignore"):
            lp += np.log(self.weights_)[None]
        return lp

    def _e_step(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Returns per-sample log-likelihood (N,), responsibilities (N, K), log_prob (N, K)."""
        lp = self._log_prob(X)
        # log-sum-exp and normalization share one exp (the E-step's largest cost)
        m = lp.max(axis=1, keepdims=True)
        m[~np.isfinite(m)] = 0.0
        e = np.exp(lp - m)
        s = e.sum(axis=1, keepdims=True)
        with np.errstate(divide="ignore"):
            ll = (np.log(s) + m)[:, 0]
        return ll, e / s, lp

    def _initial_resp_or_params(self, X: np.ndarray, lengths: list[int], rng: np.random.Generator) -> None:
        K, (N, D) = self.n_components, X.shape
        init = self.init
        if isinstance(init, str):
            if init == "kmeans++":
                centers = kmeans_plus_plus(X, K, rng)
                d2 = (X * X).sum(1)[:, None] - 2 * X @ centers.T + (centers * centers).sum(1)[None]
                resp = _hard_resp(np.argmin(d2, axis=1), K)
            elif init == "kbins":
                resp = _hard_resp(kbins_labels(lengths, K), K)
            else:  # random
                resp = rng.uniform(size=(N, K))
                resp /= resp.sum(axis=1, keepdims=True)
            self._set_params(*self._m_step(X, resp))
            return
        if not isinstance(init, Mapping):
            init = {"means": init}
        unknown = set(init) - {"means", "weights", "covariances", "resp"}
        if unknown:
            raise InputError(f"init: unknown keys {sorted(unknown)} (means, weights, covariances or resp)")
        if "resp" in init:
            resp = as_array(init["resp"], "init resp", ndim=2)
            if resp.shape != (N, K) or (resp < 0).any() or not np.isfinite(resp).all():
                raise InputError(f"init resp: expected non-negative (N, K) = {(N, K)}, got {resp.shape}")
            rs = resp.sum(axis=1, keepdims=True)
            if (rs <= 0).any():
                raise InputError(f"init resp: row {int(np.argmin(rs))} sums to zero")
            self._set_params(*self._m_step(X, resp / rs))
            return
        if "means" not in init:
            raise InputError("init: given parameters need at least 'means'")
        means = as_array(init["means"], "init means", ndim=2)
        if means.shape != (K, D):
            raise InputError(f"init means: expected shape {(K, D)}, got {means.shape} (data have D={D})")
        cov = init.get("covariances")
        if cov is None:  # covariances of the nearest-mean partition
            d2 = (X * X).sum(1)[:, None] - 2 * X @ means.T + (means * means).sum(1)[None]
            resp = _hard_resp(np.argmin(d2, axis=1), K)
            nk = resp.sum(0) + 10 * np.finfo(float).eps
            cov = estimate_covariances(X, resp, nk, means, self.covariance_type, self.reg)
        self._set_params(*self._check_params(init.get("weights"), means, cov, D))

    def _reseed(self, X: np.ndarray, resp: np.ndarray, ll: np.ndarray, data_var: float) -> int:
        """Re-seed empty or collapsed components at the worst-explained samples.

        A component is empty when it holds less than :data:`EMPTY_MASS` samples of
        responsibility, collapsed when its covariance (without ``reg``) has shrunk to a
        point (trace below 1e-12 of the data's). It moves to the sample with the lowest
        likelihood, takes the covariance of the component that explains that sample best,
        and shares that component's weight (a split).
        """
        K, D = self.n_components, X.shape[1]
        nk = resp.sum(axis=0)
        full = to_full(self.covariances_, self.covariance_type, K, D)
        spread = np.trace(full, axis1=1, axis2=2) - D * self.reg
        empty = nk < min(EMPTY_MASS, X.shape[0] / K)
        collapsed = spread <= 1e-12 * data_var
        if self.covariance_type == "tied":  # one shared covariance: only emptiness applies
            collapsed[:] = False
        bad = np.flatnonzero(empty | collapsed)
        if bad.size == 0:
            return 0
        order = np.argsort(ll)  # worst-explained samples first
        weights, means, cov = self.weights_.copy(), self.means_.copy(), self.covariances_.copy()
        for i, k in enumerate(bad):
            n = order[i % order.size]
            donor = int(np.argmax(resp[n]))
            if donor == k:
                donor = int(np.argmax(np.where(np.arange(K) == k, -np.inf, nk)))
            means[k] = X[n]
            if self.covariance_type != "tied":
                cov[k] = cov[donor]
            weights[k] = weights[donor] = 0.5 * (weights[donor] + weights[k])
        self._set_params(weights / weights.sum(), means, cov)
        return int(bad.size)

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
                samples than components, inconsistent init parameters.
        """
        seqs = as_sequences(X, lengths, name="X")
        X = np.vstack(seqs) if len(seqs) > 1 else seqs[0]
        lens = [s.shape[0] for s in seqs]
        N, D = X.shape
        K = self.n_components
        if N < K:
            raise InputError(f"X: {N} samples for {K} components")
        rng = as_rng(self.random_state)
        var = X.var(axis=0)
        if (var == 0).any():
            warnings.warn(
                f"X: dimension(s) {np.flatnonzero(var == 0).tolist()} are constant; their "
                f"variance is reg={self.reg:g}",
                DegenerateDataWarning,
                stacklevel=2,
            )
        # distinct points: a prefix usually settles it without sorting all N samples
        n_distinct = np.unique(X[: max(1000, 10 * K)], axis=0).shape[0]
        if n_distinct < K and N > max(1000, 10 * K):
            n_distinct = np.unique(X, axis=0).shape[0]
        if n_distinct < K:
            warnings.warn(
                f"X: {n_distinct} distinct points for {K} components; components will coincide",
                DegenerateDataWarning,
                stacklevel=2,
            )
        data_var = float(var.sum()) + np.finfo(float).tiny
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", DegenerateDataWarning)
            self._initial_resp_or_params(X, lens, rng)
            history: list[float] = []
            self.n_reseeded_ = 0
            self.converged_ = False
            max_reseed = 2 * K  # bounded: with fewer distinct points than K it cannot succeed
            it = 0
            bar = Progress(range(self.max_iter + 1), "GMM EM", enabled=self.verbose)
            for it in bar:
                ll, resp, _ = self._e_step(X)
                total = float(ll.sum())
                history.append(total)
                bar.info = f"log-lik {total:.6g}"
                if it > 0 and abs(total - history[-2]) <= self.tol * abs(history[-2]):
                    self.converged_ = True
                    break
                if it == self.max_iter:
                    break
                self._set_params(*self._m_step(X, resp))
                if self.n_reseeded_ < max_reseed:
                    self.n_reseeded_ += self._reseed(X, resp, ll, data_var)
        degenerate = [w for w in caught if issubclass(w.category, DegenerateDataWarning)]
        for w in caught:
            if w not in degenerate:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        if degenerate or self.n_reseeded_:
            msgs = sorted({str(w.message) for w in degenerate})
            extra = f"{self.n_reseeded_} component re-seeding(s)" if self.n_reseeded_ else ""
            warnings.warn(
                "GMM.fit: degenerate data: " + "; ".join(msgs + ([extra] if extra else [])),
                DegenerateDataWarning,
                stacklevel=2,
            )
        self.n_iter_ = it
        self.log_likelihood_history_ = history
        stage(
            f"GMM.fit: {it} iterations, log-likelihood {history[-1]:.6g}"
            + (" (converged)" if self.converged_ else ""),
            enabled=self.verbose,
        )
        self.n_features_ = D
        self.data_min_, self.data_max_ = X.min(axis=0), X.max(axis=0)
        if not self.converged_ and self.max_iter > 0 and self.tol > 0:
            warnings.warn(
                f"GMM.fit: not converged after {self.max_iter} iterations (relative change "
                f"{abs(history[-1] - history[-2]) / abs(history[-2]):.3g} > tol={self.tol:g})",
                ConvergenceWarning,
                stacklevel=2,
            )
        self._mark_fitted()
        return self

    # ------------------------------------------------------------------ evaluation
    def _check_X(self, X: Any, name: str = "X") -> np.ndarray:
        self._check_fitted()
        seqs = as_sequences(X, name=name)
        X = np.vstack(seqs) if len(seqs) > 1 else seqs[0]
        D = self.means_.shape[1]
        if X.shape[1] != D:
            raise InputError(f"{name}: has D={X.shape[1]} but the model was fitted on D={D}")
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
        rng = as_rng(self.random_state if random_state is None else random_state)
        K, D = self.means_.shape
        labels = rng.choice(K, size=int(n), p=self.weights_)
        L = np.linalg.cholesky(to_full(self.covariances_, self.covariance_type, K, D))
        z = rng.standard_normal((int(n), D))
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
    def full_covariances(self) -> np.ndarray:
        """Covariances expanded to (K, D, D) whatever ``covariance_type``."""
        self._check_fitted()
        K, D = self.means_.shape
        return to_full(self.covariances_, self.covariance_type, K, D)

    def regress(
        self,
        x_in: Any,
        in_dims: Sequence[int] | np.ndarray,
        out_dims: Sequence[int] | np.ndarray | None = None,
        multimodal: bool = False,
    ) -> tuple[np.ndarray, np.ndarray] | tuple[np.ndarray, np.ndarray, ConditionalMixture]:
        """Gaussian mixture regression ``p(x_O | x_I)`` (eq. 14-19).

        Args:
            x_in: queries, shape (N, I) ((N,) when I = 1).
            in_dims: the I input dimensions; out_dims: the O outputs (default: all others).
                Both can change at every call.
            multimodal: also return the :class:`ConditionalMixture` (eq. 14-17).

        Returns:
            ``(mean (N, O), cov (N, O, O))`` (eq. 18-19) [, ConditionalMixture].
        """
        self._check_fitted()
        D = self.means_.shape[1]
        i_dims = check_dims(in_dims, D, "in_dims")
        o_dims = np.setdiff1d(np.arange(D), i_dims) if out_dims is None else check_dims(out_dims, D, "out_dims")
        if o_dims.size == 0:
            raise InputError(f"in_dims {i_dims.tolist()} leave no output dimension (D={D})")
        return gmr(self.weights_, self.means_, self.full_covariances, x_in, i_dims, o_dims, multimodal)

    def reference(
        self,
        x_in: Any = None,
        T: int | None = None,
        in_dims: Sequence[int] | np.ndarray = (0,),
        out_dims: Sequence[int] | np.ndarray | None = None,
        reg: float = DEFAULT_REG,
        dt: float | None = None,
    ) -> Reference:
        """A :class:`~occtrl.reference.Reference` from GMR over an input (typically time).

        Give either the queries ``x_in`` (T, I), or ``T``: that many queries evenly spread
        over the training range of the (single) input dimension.

        Args:
            reg: added to the GMR covariances before inversion into precisions, in squared
                units of the outputs.
            dt: time step stored in the Reference (default: the query spacing when ``T`` is
                given with a single input, else None).

        Returns:
            ``Reference(mu (T, O), Q (T, O, O), cov (T, O, O))``.
        """
        self._check_fitted()
        i_dims = check_dims(in_dims, self.means_.shape[1], "in_dims")
        if (x_in is None) == (T is None):
            raise InputError("reference: give exactly one of x_in or T")
        if x_in is None:
            if i_dims.size != 1:
                raise InputError("reference(T=...) needs a single input dimension; give x_in otherwise")
            if int(T) < 1:
                raise InputError(f"reference: T must be >= 1, got {T}")
            lo, hi = self.data_min_[i_dims[0]], self.data_max_[i_dims[0]]
            if not (np.isfinite(lo) and np.isfinite(hi)):
                raise InputError("reference(T=...): the input range is unknown for this model; give x_in")
            x_in = np.linspace(lo, hi, int(T))
            if dt is None and int(T) > 1 and hi > lo:
                dt = float((hi - lo) / (int(T) - 1))
        mean, cov = self.regress(x_in, i_dims, out_dims)
        return Reference.from_covariances(mean, cov, reg=reg, dt=dt)

    # ------------------------------------------------------------------ Model hooks
    def _config(self) -> dict[str, Any]:
        init: Any = self.init
        if not isinstance(init, str):
            items = init.items() if isinstance(init, Mapping) else [("means", init)]
            init = {k: np.asarray(v, dtype=float).tolist() for k, v in items}
        rs = self.random_state if isinstance(self.random_state, (int, type(None))) else None
        return {
            "n_components": self.n_components,
            "covariance_type": self.covariance_type,
            "reg": self.reg,
            "init": init,
            "max_iter": self.max_iter,
            "tol": self.tol,
            "random_state": rs,
            "verbose": self.verbose,
        }

    def __repr__(self) -> str:  # the init arrays would flood the repr
        cfg = self._config()
        if not isinstance(cfg["init"], str):
            cfg["init"] = "<given>"
        args = ", ".join(f"{k}={v!r}" for k, v in cfg.items())
        status = self._size() if self._fitted else "not fitted"
        return f"GMM({args}) [{status}]"

    def _size(self) -> str:
        K, D = self.means_.shape
        return f"K={K}, D={D}, {self.n_parameters()} parameters"

    def _state(self) -> dict[str, np.ndarray]:
        D = self.means_.shape[1]
        return {
            "weights": self.weights_,
            "means": self.means_,
            "covariances": self.covariances_,
            "log_likelihood_history": np.asarray(self.log_likelihood_history_, dtype=float),
            "n_iter": np.array(self.n_iter_),
            "converged": np.array(self.converged_),
            "n_reseeded": np.array(self.n_reseeded_),
            "data_min": getattr(self, "data_min_", np.full(D, np.nan)),
            "data_max": getattr(self, "data_max_", np.full(D, np.nan)),
        }

    def _set_state(self, state: dict[str, np.ndarray]) -> None:
        self._set_params(state["weights"], state["means"], state["covariances"])
        self.log_likelihood_history_ = state["log_likelihood_history"].tolist()
        self.n_iter_ = int(state["n_iter"])
        self.converged_ = bool(state["converged"])
        self.n_reseeded_ = int(state["n_reseeded"])
        self.n_features_ = self.means_.shape[1]
        self.data_min_, self.data_max_ = state["data_min"], state["data_max"]
