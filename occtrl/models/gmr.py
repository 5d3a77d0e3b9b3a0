"""Gaussian mixture regression (chapter section 3.4, eq. 14-19), the functional core.

Used by :class:`GMM` and by HMM/HSMM states alike: any mixture ``(priors, means, covs)``
can be conditioned on any subset of its dimensions, changeable at every call.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validation import as_array, check_dims, check_finite, check_magnitude
from ..exceptions import InputError
from .gaussian import condition_gaussian


@dataclass(frozen=True)
class ConditionalMixture:
    """The multimodal conditional ``p(x_O | x_I)`` at N queries (eq. 14-17).

    Attributes:
        weights: ``h_k(x_I)``, shape (N, K), rows sum to one (eq. 17).
        means: conditional means ``mu_k(x_I)``, shape (N, K, O) (eq. 15).
        covariances: conditional covariances, shape (K, O, O) (eq. 16; independent of x_I).
    """

    weights: np.ndarray
    means: np.ndarray
    covariances: np.ndarray


def gmr(
    priors: np.ndarray,
    means: np.ndarray,
    covariances: np.ndarray,
    x_in: np.ndarray,
    in_dims: np.ndarray | list[int],
    out_dims: np.ndarray | list[int],
    multimodal: bool = False,
) -> tuple[np.ndarray, np.ndarray] | tuple[np.ndarray, np.ndarray, ConditionalMixture]:
    """Condition a Gaussian mixture on ``x_in`` and moment-match the result (eq. 18-19).

    Args:
        priors: mixing weights, shape (K,) (or (N, K) with per-query components).
        means: shape (K, D), or (N, K, D) for a different mixture at each query (e.g. a
            TP-GMM in moving frames).
        covariances: full covariances, shape (K, D, D) or (N, K, D, D).
        x_in: queries, shape (N, I) (or (N,) when I = 1, or (I,) for one query when I > 1).
        in_dims: I input dimensions; out_dims: O output dimensions (disjoint).
        multimodal: also return the full conditional mixture.

    Returns:
        ``(mean (N, O), cov (N, O, O))`` and, when ``multimodal``, the
        :class:`ConditionalMixture`. Queries far from every component fall back on the
        component with the largest log-weight (no NaN).

    Raises:
        InputError: inconsistent shapes, non-finite parameters or queries, priors that are
            negative, non-finite or sum to zero, overlapping dimensions.
    """
    means = as_array(means, "gmr: means")
    covariances = as_array(covariances, "gmr: covariances")
    if means.ndim not in (2, 3) or covariances.shape != means.shape + means.shape[-1:]:
        raise InputError(
            f"gmr: means (K, D) or (N, K, D) and covariances (..., K, D, D) expected, got shapes "
            f"{means.shape} and {covariances.shape}"
        )
    K, D = means.shape[-2:]
    if not (np.isfinite(means).all() and np.isfinite(covariances).all()):
        raise InputError("gmr: means and covariances must be finite")
    priors = check_priors(priors, K)
    i_dims = check_dims(in_dims, D, "in_dims")
    o_dims = check_dims(out_dims, D, "out_dims")
    if set(i_dims.tolist()) & set(o_dims.tolist()):
        raise InputError(f"in_dims {i_dims.tolist()} and out_dims {o_dims.tolist()} overlap")
    x = as_array(x_in, "x_in")
    if x.ndim == 0:
        x = x.reshape(1, 1)
    elif x.ndim == 1:
        x = x[:, None] if i_dims.size == 1 else x[None, :]
    if x.ndim != 2 or x.shape[1] != i_dims.size:
        raise InputError(f"x_in: expected (N, {i_dims.size}) for in_dims {i_dims.tolist()}, got shape {np.shape(x_in)}")
    check_finite(x, "x_in")
    check_magnitude(x, "x_in")
    if priors.ndim == 2 and priors.shape[0] != x.shape[0]:
        raise InputError(f"gmr: {priors.shape[0]} rows of priors for {x.shape[0]} queries")
    if means.ndim == 3 and means.shape[0] != x.shape[0]:
        raise InputError(f"gmr: {means.shape[0]} per-query mixtures for {x.shape[0]} queries")
    try:
        mu, sigma, log_h = condition_gaussian(means, covariances, x, i_dims, o_dims)
    except np.linalg.LinAlgError:  # (checked here, not before: the factorization is the check)
        raise InputError(f"gmr: covariances: the input block (in_dims {i_dims.tolist()}) of a component is not positive definite") from None
    with np.errstate(divide="ignore"):
        log_w = log_h + np.log(priors)
    # eq. 17; normalized by the sum (not by exp(logsumexp)) so rows sum to one even when
    # the log-weights are huge in magnitude (queries far from every component)
    h = np.exp(log_w - np.max(log_w, axis=1, keepdims=True))
    h /= h.sum(axis=1, keepdims=True)
    mean = np.einsum("nk,nko->no", h, mu)  # eq. 18
    diff = mu - mean[:, None, :]
    hd = h[..., None] * diff
    # eq. 19: sum_k h_k (Sigma_k + mu_k mu_k^T) - mu mu^T, written on centered means
    spread = np.swapaxes(hd, 1, 2) @ diff  # (N, O, O) batched GEMM over queries
    if sigma.ndim == 3:
        cov = (h @ sigma.reshape(K, -1)).reshape(spread.shape) + spread
    else:
        cov = np.einsum("nk,nkoq->noq", h, sigma) + spread
    cov = 0.5 * (cov + np.swapaxes(cov, 1, 2))
    if multimodal:
        return mean, cov, ConditionalMixture(h, mu, sigma)
    return mean, cov


def check_priors(priors: Any, K: int) -> np.ndarray:
    """Mixture weights (K,) or per query (N, K): finite, non-negative, each row with a
    positive sum; returned normalized."""
    w = as_array(priors, "priors")
    if w.ndim not in (1, 2) or w.shape[-1] != K:
        raise InputError(f"priors: expected (K,) or (N, K) weights with K={K}, got shape {w.shape}")
    if not np.isfinite(w).all() or (w < 0).any():
        raise InputError("priors: weights must be finite and non-negative")
    total = w.sum(-1, keepdims=True)
    if (total <= 0).any():
        raise InputError("priors: every row of weights needs a positive sum")
    return w / total
