"""Gaussian densities and covariance estimation shared by GMM, HMM, HSMM and TP-GMM.

One implementation of the four covariance types of Fig. 5 (``full``, ``diag``,
``spherical``, ``tied``), stored in their native shapes (as scikit-learn does):

=========== ==============
type        shape
=========== ==============
full        (K, D, D)
diag        (K, D)
spherical   (K,)
tied        (D, D)
=========== ==============

``reg`` is always added to the diagonal of every covariance, in squared units of the data.
Log-densities are computed from Cholesky factors of the precisions, never from inverses.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..exceptions import DegenerateDataWarning, InputError

COVARIANCE_TYPES = ("full", "diag", "spherical", "tied")
LOG_2PI = np.log(2.0 * np.pi)


def check_covariance_type(covariance_type: str) -> str:
    """Raise unless ``covariance_type`` is one of :data:`COVARIANCE_TYPES`."""
    if covariance_type not in COVARIANCE_TYPES:
        raise InputError(f"covariance_type must be one of {COVARIANCE_TYPES}, got {covariance_type!r}")
    return covariance_type


def estimate_covariances(
    X: np.ndarray,
    resp: np.ndarray,
    nk: np.ndarray,
    means: np.ndarray,
    covariance_type: str,
    reg: float,
) -> np.ndarray:
    """M-step covariances from weighted data.

    Args:
        X: data, shape (N, D).
        resp: responsibilities (or any non-negative weights), shape (N, K).
        nk: ``resp.sum(0)`` (kept positive by the caller), shape (K,).
        means: weighted means, shape (K, D).
        covariance_type: one of :data:`COVARIANCE_TYPES`.
        reg: added to every diagonal, in squared units of ``X``.

    Returns:
        covariances in the native shape of ``covariance_type``.
    """
    K, D = means.shape
    if covariance_type == "full":
        cov = np.empty((K, D, D))
        for k in range(K):  # K is small; each product is a BLAS call over N
            diff = X - means[k]
            cov[k] = (resp[:, k] * diff.T) @ diff / nk[k]
            cov[k].flat[:: D + 1] += reg
        return cov
    if covariance_type == "tied":
        cov = X.T @ X - (nk * means.T) @ means
        cov /= nk.sum()
        cov = 0.5 * (cov + cov.T)
        cov.flat[:: D + 1] += reg
        return cov
    avg_X2 = resp.T @ (X * X) / nk[:, None]
    avg_means2 = means**2
    avg_X_means = means * (resp.T @ X) / nk[:, None]
    diag = avg_X2 - 2 * avg_X_means + avg_means2 + reg
    if covariance_type == "diag":
        return diag
    return diag.mean(axis=1)  # spherical


def precision_cholesky(cov: np.ndarray, covariance_type: str) -> np.ndarray:
    """Upper Cholesky factor ``U`` of the precision (``P = U U^T``), in native shape.

    A matrix that is not numerically positive definite (a collapsed component) has its
    eigenvalues floored at ``1e-12 * trace`` and a :class:`DegenerateDataWarning` is issued.
    """
    if covariance_type in ("full", "tied"):
        C = cov[None] if covariance_type == "tied" else cov
        D = C.shape[-1]
        out = np.empty_like(C)
        for k in range(C.shape[0]):
            try:
                L = np.linalg.cholesky(C[k])
            except np.linalg.LinAlgError:
                w, V = np.linalg.eigh(0.5 * (C[k] + C[k].T))
                floor = max(1e-12 * abs(w).sum(), np.finfo(float).tiny)
                warnings.warn(
                    f"covariance of component {k} is not positive definite; eigenvalues "
                    f"floored at {floor:.3g} (increase reg)",
                    DegenerateDataWarning,
                    stacklevel=3,
                )
                L = np.linalg.cholesky((V * np.maximum(w, floor)) @ V.T)
            out[k] = np.linalg.solve(L, np.eye(D)).T  # (L^-1)^T is upper: P = L^-T L^-1
        return out[0] if covariance_type == "tied" else out
    if np.any(cov <= 0):
        warnings.warn("non-positive variance floored (increase reg)", DegenerateDataWarning, stacklevel=3)
        cov = np.maximum(cov, np.finfo(float).tiny)
    return 1.0 / np.sqrt(cov)


def log_gaussian(X: np.ndarray, means: np.ndarray, prec_chol: np.ndarray, covariance_type: str) -> np.ndarray:
    """Log-densities ``log N(x_n | mu_k, Sigma_k)``, shape (N, K), vectorized over samples.

    Args:
        X: data, shape (N, D).
        means: shape (K, D).
        prec_chol: from :func:`precision_cholesky`.
        covariance_type: one of :data:`COVARIANCE_TYPES`.
    """
    N, D = X.shape
    K = means.shape[0]
    if covariance_type == "full":
        log_det = np.log(np.diagonal(prec_chol, axis1=1, axis2=2)).sum(axis=1)
        # one BLAS call for all components: X (N, D) @ [U_1 ... U_K] (D, K D)
        U = np.swapaxes(prec_chol, 0, 1).reshape(D, K * D)
        Y = (X @ U).reshape(N, K, D)
        Y -= np.einsum("kd,kde->ke", means, prec_chol)[None]
        maha = np.einsum("nkd,nkd->nk", Y, Y)
    elif covariance_type == "tied":
        log_det = np.full(K, np.log(np.diag(prec_chol)).sum())
        Y = X @ prec_chol
        M = means @ prec_chol
        maha = (Y * Y).sum(1)[:, None] - 2 * Y @ M.T + (M * M).sum(1)[None]
    elif covariance_type == "diag":
        log_det = np.log(prec_chol).sum(axis=1)
        P = prec_chol**2
        maha = (X * X) @ P.T - 2 * X @ (means * P).T + (means**2 * P).sum(1)[None]
    else:
        log_det = D * np.log(prec_chol)
        P = prec_chol**2
        maha = ((X * X).sum(1)[:, None] - 2 * X @ means.T + (means**2).sum(1)[None]) * P[None]
    return -0.5 * (D * LOG_2PI + np.maximum(maha, 0.0)) + log_det[None]


def to_full(cov: np.ndarray, covariance_type: str, n_components: int, n_features: int) -> np.ndarray:
    """Expand native-shape covariances to full matrices, shape (K, D, D)."""
    K, D = n_components, n_features
    if covariance_type == "full":
        return np.array(cov, dtype=float)
    if covariance_type == "tied":
        return np.broadcast_to(cov, (K, D, D)).copy()
    if covariance_type == "diag":
        return np.einsum("kd,de->kde", cov, np.eye(D))
    return cov[:, None, None] * np.eye(D)[None]


def logsumexp(a: np.ndarray, axis: int) -> np.ndarray:
    """Stable ``log(sum(exp(a)))`` along ``axis``; all ``-inf`` gives ``-inf`` (no NaN)."""
    amax = np.max(a, axis=axis, keepdims=True)
    amax = np.where(np.isfinite(amax), amax, 0.0)
    with np.errstate(divide="ignore"):
        out = np.log(np.sum(np.exp(a - amax), axis=axis, keepdims=True)) + amax
    return np.squeeze(out, axis=axis)


def condition_gaussian(
    mean: np.ndarray, cov: np.ndarray, x_in: np.ndarray, in_dims: np.ndarray, out_dims: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Condition Gaussians on their input dimensions (eq. 15-16), vectorized.

    The components are either shared by all queries (``mean (K, D)``, ``cov (K, D, D)``) or
    given per query (``mean (N, K, D)``, ``cov (N, K, D, D)``, e.g. a TP-GMM whose frames
    move with time).

    Args:
        mean: shape (K, D) or (N, K, D).
        cov: full covariances, shape (K, D, D) or (N, K, D, D).
        x_in: query inputs, shape (N, I).
        in_dims, out_dims: index arrays of lengths I and O.

    Returns:
        ``(mu, sigma, log_h)``: conditional means (N, K, O), conditional covariances
        (K, O, O) (or (N, K, O, O) for per-query components; independent of the query) and
        input log-densities ``log N(x_in | mu_I, Sigma_II)`` of shape (N, K) (the
        unnormalized log of eq. 17's weights).
    """
    S_ii = cov[..., in_dims[:, None], in_dims]
    S_oi = cov[..., out_dims[:, None], in_dims]
    S_oo = cov[..., out_dims[:, None], out_dims]
    L = np.linalg.cholesky(S_ii)
    # gain A_k = S_oi S_ii^-1 via two triangular solves on the transposes
    Y = np.linalg.solve(L, np.swapaxes(S_oi, -1, -2))  # L^-1 S_io
    A = np.swapaxes(np.linalg.solve(np.swapaxes(L, -1, -2), Y), -1, -2)  # (..., K, O, I)
    sigma = S_oo - np.swapaxes(Y, -1, -2) @ Y
    sigma = 0.5 * (sigma + np.swapaxes(sigma, -1, -2))
    diff = x_in[:, None, :] - mean[..., in_dims]  # (N, K, I)
    mu = mean[..., out_dims] + (A @ diff[..., None])[..., 0]  # eq. 15
    z = np.linalg.solve(L, diff[..., None])[..., 0]  # (N, K, I)
    log_det = np.log(np.diagonal(L, axis1=-2, axis2=-1)).sum(-1)
    log_h = -0.5 * (in_dims.size * LOG_2PI + (z * z).sum(-1)) - log_det
    return mu, sigma, log_h


def gaussian_product(means: np.ndarray, precisions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Product of Gaussians ``prod_j N(mu_j, Q_j^-1)`` (TP-GMM, section 4.1), vectorized.

    Args:
        means: shape (..., P, D), one mean per factor.
        precisions: shape (..., P, D, D).

    Returns:
        ``(mean, cov, precision)`` of the (renormalized) product, shapes (..., D), (..., D, D),
        (..., D, D): ``Q = sum_j Q_j``, ``mu = Q^-1 sum_j Q_j mu_j`` (solved by Cholesky).
    """
    Q = precisions.sum(axis=-3)
    Q = 0.5 * (Q + np.swapaxes(Q, -1, -2))
    rhs = np.einsum("...pij,...pj->...i", precisions, means)
    L = np.linalg.cholesky(Q)
    D = Q.shape[-1]
    Linv = np.linalg.solve(L, np.broadcast_to(np.eye(D), Q.shape))
    cov = np.swapaxes(Linv, -1, -2) @ Linv
    mean = np.einsum("...ij,...j->...i", cov, rhs)
    return mean, 0.5 * (cov + np.swapaxes(cov, -1, -2)), Q
