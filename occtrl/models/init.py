"""Initializations of mixture and Markov models: k-means++ and time-split k-bins.

Shared by GMM, HMM, HSMM and TP-GMM. Both return means ``(K, D)``; :func:`kbins` can also
return the segment covariances and priors, and :func:`kbins_labels` gives the segment of
every sample (hard responsibilities) for models that start from an M-step.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from .._validation import as_array, check_count, check_finite, check_real, check_spread
from ..exceptions import DegenerateDataWarning, InputError
from .sequences import as_sequences


def as_rng(random_state: Any) -> np.random.Generator:
    """A ``numpy.random.Generator`` from a Generator, an int seed or None."""
    if isinstance(random_state, np.random.Generator):
        return random_state
    if isinstance(random_state, np.random.RandomState):  # legacy: derive a seed from it
        return np.random.default_rng(random_state.randint(2**31 - 1))
    return np.random.default_rng(random_state)


def kmeans_plus_plus(X: np.ndarray, K: int, random_state: Any = None) -> np.ndarray:
    """k-means++ seeding (Arthur & Vassilvitskii, 2007) with greedy local trials.

    As scikit-learn's ``kmeans_plusplus``: the first center is a uniformly drawn sample;
    each next center is the best (lowest total squared distance) of ``2 + log K`` candidates
    drawn with probability proportional to the squared distance to the closest center.

    Args:
        X: data, shape (N, D).
        K: number of centers (>= 1).
        random_state: ``numpy.random.Generator``, int seed or None.

    Returns:
        centers, shape (K, D) (rows of ``X``). When ``X`` has fewer than K distinct points,
        the remaining centers repeat samples and a :class:`DegenerateDataWarning` is issued.
    """
    X = as_array(X, "kmeans_plus_plus: X")
    if X.ndim != 2 or X.shape[0] == 0:
        raise InputError(f"kmeans_plus_plus: X must be (N, D) with N >= 1, got shape {X.shape}")
    check_finite(X, "kmeans_plus_plus: X")
    K = check_count(K, "kmeans_plus_plus: K")
    rng = as_rng(random_state)
    N = X.shape[0]
    n_trials = 2 + int(np.log(K))
    sq = np.einsum("ij,ij->i", X, X)

    def sqdist(C: np.ndarray) -> np.ndarray:  # (len(C), N), clipped: cancellation can go < 0
        return np.maximum(np.einsum("ij,ij->i", C, C)[:, None] - 2.0 * C @ X.T + sq[None], 0.0)

    idx = np.empty(K, dtype=int)
    idx[0] = rng.integers(N)
    closest = sqdist(X[idx[:1]])[0]
    degenerate = False
    for k in range(1, K):
        pot = closest.sum()
        if pot <= 0.0:  # every sample sits on a center: fewer distinct points than K
            degenerate = True
            idx[k] = rng.integers(N)
            continue
        cand = np.searchsorted(np.cumsum(closest), rng.random(n_trials) * pot)
        cand = np.minimum(cand, N - 1)
        d_cand = np.minimum(closest[None], sqdist(X[cand]))
        best = int(np.argmin(d_cand.sum(axis=1)))
        idx[k] = cand[best]
        closest = d_cand[best]
    if degenerate:
        warnings.warn(
            f"kmeans_plus_plus: fewer distinct points than K={K}; some centers are repeated",
            DegenerateDataWarning,
            stacklevel=2,
        )
    return X[idx].copy()


def _segment_bounds(T: int, K: int) -> np.ndarray:
    """Start indices of K nearly equal segments of ``range(T)``, plus T (length K + 1)."""
    return np.round(np.linspace(0, T, K + 1)).astype(int)


def kbins_labels(lengths: Sequence[int] | np.ndarray, K: int) -> np.ndarray:
    """Segment label of every sample when each sequence is cut into K equal time segments.

    Args:
        lengths: T_m of each sequence (each >= K).
        K: number of segments.

    Returns:
        labels in ``range(K)``, shape (sum T_m,), non-decreasing within each sequence.
    """
    out = []
    for m, T in enumerate(np.asarray(lengths, dtype=int)):
        if T < K:
            raise InputError(f"kbins: sequence {m} has {T} samples, fewer than K={K} segments")
        b = _segment_bounds(int(T), K)
        out.append(np.repeat(np.arange(K), np.diff(b)))
    return np.concatenate(out)


def kbins(
    sequences: Any,
    K: int,
    *,
    return_params: bool = False,
    reg: float = 0.0,
) -> np.ndarray | tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Time-split ("k-bins") initialization: each sequence cut into K equal segments.

    Segment k of every sequence is pooled; its mean becomes state/component k. This is the
    usual initialization of left-right HMMs/HSMMs and of GMMs on time-indexed data.

    Args:
        sequences: a list of (T_m, D) arrays (or anything :func:`as_sequences` accepts).
        K: number of segments (each sequence needs at least K samples).
        return_params: also return covariances and priors.
        reg: added to the diagonal of every covariance, in squared units of the data.

    Returns:
        means (K, D); with ``return_params``, ``(means (K, D), covariances (K, D, D),
        priors (K,))`` where the covariances are the (biased, 1/N) sample covariances of
        each pooled segment plus ``reg`` on the diagonal and the priors the segment sizes
        over the total.
    """
    K = check_count(K, "kbins: K")
    reg = check_real(reg, "kbins: reg", unit="squared data units")
    seqs = as_sequences(sequences, name="kbins")
    labels = kbins_labels([len(s) for s in seqs], K)
    X = np.vstack(seqs)
    resp = np.zeros((X.shape[0], K))
    resp[np.arange(X.shape[0]), labels] = 1.0
    nk = resp.sum(axis=0)
    means = resp.T @ X / nk[:, None]
    if not return_params:
        return means
    check_spread(X, "kbins")
    D = X.shape[1]
    covs = np.empty((K, D, D))
    for k in range(K):
        diff = X[labels == k] - means[k]
        covs[k] = diff.T @ diff / nk[k]
        covs[k].flat[:: D + 1] += reg
    return means, covs, nk / nk.sum()
