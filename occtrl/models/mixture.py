"""Shared pieces of mixture EM (:class:`~occtrl.models.gmm.GMM` and
:class:`~occtrl.models.tpgmm.TPGMM`): initial responsibilities, user-given parameters,
re-seeding of empty or collapsed components, warnings about degenerate input."""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np

from .._validation import as_array
from ..exceptions import DegenerateDataWarning, InputError
from .init import kbins_labels, kmeans_plus_plus

INIT_METHODS = ("kmeans++", "kbins", "random")

#: Responsibility mass (in samples) below which a component counts as empty.
EMPTY_MASS = 1.0

#: A component whose covariance trace (without reg) falls below this fraction of the data's
#: total variance has collapsed on a point.
COLLAPSED = 1e-10


def hard_responsibilities(labels: np.ndarray, K: int) -> np.ndarray:
    """One-hot responsibilities (N, K) of a labelling (N,)."""
    resp = np.zeros((labels.size, K))
    resp[np.arange(labels.size), labels] = 1.0
    return resp


def nearest(X: np.ndarray, centers: np.ndarray) -> np.ndarray:
    """Index of the nearest center (squared Euclidean distance) of every row of X."""
    d2 = (X * X).sum(1)[:, None] - 2 * X @ centers.T + (centers * centers).sum(1)[None]
    return np.argmin(d2, axis=1)


def initial_responsibilities(X: np.ndarray, K: int, method: str, lengths: list[int], rng: np.random.Generator) -> np.ndarray:
    """Responsibilities (N, K) from which the first M-step of a mixture starts.

    ``"kmeans++"``: each sample to its nearest k-means++ seed; ``"kbins"``: the time segment
    of each sample (each sequence cut into K); ``"random"``: uniform random rows, normalized.
    """
    if method == "kmeans++":
        return hard_responsibilities(nearest(X, kmeans_plus_plus(X, K, rng)), K)
    if method == "kbins":
        return hard_responsibilities(kbins_labels(lengths, K), K)
    resp = rng.uniform(size=(X.shape[0], K))
    return resp / resp.sum(axis=1, keepdims=True)


def check_init(init: Any) -> Any:
    """A mixture's ``init``: a method name, a mapping of parameters, or an array of means."""
    if isinstance(init, str):
        if init not in INIT_METHODS:
            raise InputError(f"init must be one of {INIT_METHODS} or given parameters, got {init!r}")
        return init
    if isinstance(init, Mapping):
        unknown = set(init) - {"means", "weights", "covariances", "resp"}
        if unknown:
            raise InputError(f"init: unknown keys {sorted(unknown)} (means, weights, covariances or resp)")
        return init
    if init is None:
        raise InputError(f"init must be one of {INIT_METHODS} or given parameters, got None")
    return init


def given_responsibilities(resp: Any, N: int, K: int) -> np.ndarray:
    """User-given responsibilities (N, K): non-negative, finite, no empty row; normalized."""
    r = as_array(resp, "init resp", ndim=2)
    if r.shape != (N, K) or (r < 0).any() or not np.isfinite(r).all():
        raise InputError(f"init resp: expected non-negative finite (N, K) = {(N, K)}, got shape {r.shape}")
    rs = r.sum(axis=1, keepdims=True)
    if (rs <= 0).any():
        raise InputError(f"init resp: row {int(np.argmin(rs))} sums to zero")
    return r / rs


def reseed(
    weights: np.ndarray, means: np.ndarray, cov: np.ndarray, X: np.ndarray, resp: np.ndarray, ll: np.ndarray, bad: np.ndarray, tied: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Move the components ``bad`` to the worst-explained samples (lowest ``ll``).

    Each takes the covariance of the component that explains its sample best (the donor,
    unless the covariance is tied) and shares the donor's weight (a split). Works on any
    per-component parameter layout (GMM (K, D), TP-GMM (K, P, D)).
    """
    order = np.argsort(ll)
    weights, means, cov = weights.copy(), means.copy(), cov.copy()
    K = weights.size
    for i, k in enumerate(bad):
        n = order[i % order.size]
        donor = int(np.argmax(np.where(np.arange(K) == k, -np.inf, resp[n])))
        means[k] = X[n]
        if not tied:
            cov[k] = cov[donor]
        weights[k] = weights[donor] = 0.5 * (weights[donor] + weights[k])
    return weights / weights.sum(), means, cov


def warn_degenerate_input(X: np.ndarray, K: int, reg: float, name: str = "X") -> None:
    """Warn about constant dimensions and fewer distinct points than components."""
    var = X.var(axis=0)
    if (var == 0).any():
        warnings.warn(
            f"{name}: dimension(s) {np.flatnonzero(var == 0).tolist()} are constant; their variance is reg={reg:g}",
            DegenerateDataWarning,
            stacklevel=3,
        )
    # distinct points: a prefix usually settles it without sorting all N samples
    N, n = X.shape[0], max(1000, 10 * K)
    n_distinct = np.unique(X[:n], axis=0).shape[0]
    if n_distinct < K and N > n:
        n_distinct = np.unique(X, axis=0).shape[0]
    if n_distinct < K:
        warnings.warn(f"{name}: {n_distinct} distinct points for {K} components; components will coincide", DegenerateDataWarning, stacklevel=3)


def init_config(init: Any) -> Any:
    """``init`` as JSON-serializable configuration (given arrays as nested lists)."""
    if isinstance(init, str):
        return init
    items = init.items() if isinstance(init, Mapping) else [("means", init)]
    return {k: np.asarray(v, dtype=float).tolist() for k, v in items}
