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

    Every type is computed from the centered samples ``x_n - mu_k`` (not as
    ``E[x x^T] - mu mu^T``, which cancels catastrophically for data far from the origin and
    can turn negative), so the result is positive semi-definite before ``reg`` is added.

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
    # one component at a time on (D, N) buffers: a (K, N, D) block of centered samples is
    # several times slower to build and reduce (memory traffic, and numpy's broadcasting
    # over a short last axis), as is any (N, D) layout
    XT = np.ascontiguousarray(X.T, dtype=float)
    r = np.ascontiguousarray(resp.T)  # (K, N)
    d = np.empty_like(XT)
    if covariance_type in ("full", "tied"):
        cov = np.empty((K, D, D))
        w = np.empty_like(d)
        for k in range(K):
            np.subtract(XT, means[k][:, None], out=d)
            np.multiply(d, r[k], out=w)
            np.matmul(w, d.T, out=cov[k])
        if covariance_type == "tied":
            cov = cov.sum(0) / nk.sum()
            cov = 0.5 * (cov + cov.T)
            cov.flat[:: D + 1] += reg
            return cov
        cov /= nk[:, None, None]
        cov[:, np.arange(D), np.arange(D)] += reg
        return cov
    diag = np.empty((K, D))
    for k in range(K):
        np.subtract(XT, means[k][:, None], out=d)
        np.multiply(d, d, out=d)
        np.matmul(d, r[k], out=diag[k])
    diag /= nk[:, None]
    diag += reg
    if covariance_type == "diag":
        return diag
    return diag.mean(axis=1)  # spherical


def repair_covariances(cov: np.ndarray, covariance_type: str, floor: float = 0.0) -> np.ndarray:
    """Covariances made positive definite with eigenvalues (variances for ``diag`` and
    ``spherical``) of at least ``floor`` (squared units of the data).

    Returns the input itself when nothing is to repair, else a copy in which every failing
    matrix has its eigenvalues floored at ``max(floor, 1e-12 * trace)`` (a collapsed
    component), with a :class:`DegenerateDataWarning` naming the component.
    """
    if covariance_type in ("diag", "spherical"):
        bad = ~(cov > floor)
        if not bad.any():
            return cov
        k = int(np.argwhere(bad)[0][0]) if covariance_type == "diag" else int(np.flatnonzero(bad)[0])
        f = max(floor, np.finfo(float).tiny)
        warnings.warn(f"variance of component {k} ({np.min(cov):.3g}) floored at {f:.3g} (increase reg)", DegenerateDataWarning, stacklevel=3)
        return np.where(bad, f, cov)
    C = cov[None] if covariance_type == "tied" else cov
    if floor <= 0:
        try:
            np.linalg.cholesky(C)
            return cov
        except np.linalg.LinAlgError:
            pass
    w, V = np.linalg.eigh(0.5 * (C + np.swapaxes(C, 1, 2)))
    f = np.maximum(np.maximum(floor, 1e-12 * np.abs(w).sum(1)), np.finfo(float).tiny)
    bad = np.flatnonzero(w[:, 0] <= f)  # above 1e-12 * trace, Cholesky cannot fail
    if bad.size == 0:
        return cov
    out = C.copy()
    for k in bad:
        out[k] = (V[k] * np.maximum(w[k], f[k])) @ V[k].T
        warnings.warn(
            f"covariance of component {k} is not positive definite (min eigenvalue {w[k, 0]:.3g}); "
            f"eigenvalues floored at {f[k]:.3g} (increase reg)",
            DegenerateDataWarning,
            stacklevel=3,
        )
    return out[0] if covariance_type == "tied" else out


def covariance_factors(cov: np.ndarray, covariance_type: str, floor: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """:func:`repair_covariances` and :func:`precision_cholesky` in one pass: the Cholesky
    factors serve both the precision and a cheap bound on the smallest eigenvalue
    (``lambda_min >= 1 / ||L^-1||_F^2``); eigenvalues are computed only for matrices whose
    bound does not clear ``floor``.

    Returns:
        ``(cov, prec_chol)``: the (possibly repaired) covariances and the upper Cholesky
        factors of their precisions, native shapes.
    """
    if covariance_type in ("diag", "spherical"):
        cov = repair_covariances(cov, covariance_type, floor)
        return cov, 1.0 / np.sqrt(cov)
    C = cov[None] if covariance_type == "tied" else cov
    try:
        Linv = np.linalg.inv(np.linalg.cholesky(C))
        ok = floor <= 0 or bool((1.0 / np.einsum("kij,kij->k", Linv, Linv) > floor).all())
    except np.linalg.LinAlgError:
        ok = False
    if not ok:
        cov = repair_covariances(cov, covariance_type, floor)
        C = cov[None] if covariance_type == "tied" else cov
        Linv = np.linalg.inv(np.linalg.cholesky(C))
    out = np.triu(np.swapaxes(Linv, 1, 2))  # (L^-1)^T is upper: P = L^-T L^-1
    return cov, (out[0] if covariance_type == "tied" else out)


def precision_cholesky(cov: np.ndarray, covariance_type: str) -> np.ndarray:
    """Upper Cholesky factor ``U`` of the precision (``P = U U^T``), in native shape.

    A matrix that is not numerically positive definite (a collapsed component) is first
    repaired by :func:`repair_covariances` (with a :class:`DegenerateDataWarning`).
    """
    cov = repair_covariances(cov, covariance_type)
    if covariance_type in ("full", "tied"):
        C = cov[None] if covariance_type == "tied" else cov
        L = np.linalg.cholesky(C)
        out = np.triu(np.swapaxes(np.linalg.inv(L), 1, 2))  # (L^-1)^T is upper: P = L^-T L^-1
        return out[0] if covariance_type == "tied" else out
    return 1.0 / np.sqrt(cov)


def log_gaussian(X: np.ndarray, means: np.ndarray, prec_chol: np.ndarray, covariance_type: str) -> np.ndarray:
    """Log-densities ``log N(x_n | mu_k, Sigma_k)``, shape (N, K), vectorized over samples.

    Samples and means are first shifted by the mean of the means, so that the expanded
    quadratic forms below do not cancel for data far from the origin.

    Args:
        X: data, shape (N, D).
        means: shape (K, D).
        prec_chol: from :func:`precision_cholesky`.
        covariance_type: one of :data:`COVARIANCE_TYPES`.

    Returns:
        shape (N, K): the transpose of a C-ordered (K, N) array (``.T`` gives it back
        without a copy).
    """
    N, D = X.shape
    K = means.shape[0]
    c = means.mean(axis=0)
    # state-major (K, N) work: every elementwise step runs along the N samples (numpy's
    # broadcasting over a short last axis of K or D is several times slower)
    XT = np.subtract(X.T, c[:, None], out=np.empty((D, N)))
    means = means - c
    ones = np.ones(D)
    if covariance_type == "full":
        log_det = np.log(np.diagonal(prec_chol, axis1=1, axis2=2)).sum(axis=1)
        # one BLAS call for all components: [U_1 ... U_K]^T (K D, D) @ X^T (D, N)
        W = np.swapaxes(prec_chol, 1, 2).reshape(K * D, D)
        Y = W @ XT
        Y -= np.einsum("kd,kde->ke", means, prec_chol).reshape(K * D, 1)
        Y *= Y
        maha = np.matmul(ones, Y.reshape(K, D, N))
    elif covariance_type == "tied":
        log_det = np.full(K, np.log(np.diag(prec_chol)).sum())
        Y = prec_chol.T @ XT
        M = means @ prec_chol
        maha = M @ Y
        maha *= -2.0
        maha += (ones @ (Y * Y))[None]
        maha += (M * M).sum(1)[:, None]
    elif covariance_type == "diag":
        log_det = np.log(prec_chol).sum(axis=1)
        P = prec_chol**2
        maha = (means * P) @ XT
        maha *= -2.0
        maha += P @ (XT * XT)
        maha += (means**2 * P).sum(1)[:, None]
    else:
        log_det = D * np.log(prec_chol)
        P = prec_chol**2
        maha = means @ XT
        maha *= -2.0
        maha += (ones @ (XT * XT))[None]
        maha += (means**2).sum(1)[:, None]
        maha *= P[:, None]
    np.maximum(maha, 0.0, out=maha)
    maha *= -0.5
    maha += (log_det - 0.5 * D * LOG_2PI)[:, None]
    return maha.T  # (N, K), a view of the state-major array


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


def max_last(a: np.ndarray) -> np.ndarray:
    """``a.max(axis=-1)`` for a short last axis (the states): K - 1 elementwise maxima over
    whole planes, several times faster than numpy's reduction along a short axis."""
    out = a[..., 0].copy()
    for k in range(1, a.shape[-1]):
        np.maximum(out, a[..., k], out=out)
    return out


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
    # L^-1 of the small (I, I) factors, once per component; the queries then only see
    # batched matrix products (no per-query factorization or solve)
    Linv = np.linalg.inv(L)
    Y = Linv @ np.swapaxes(S_oi, -1, -2)  # L^-1 S_io
    A = np.swapaxes(Y, -1, -2) @ Linv  # gain S_oi S_ii^-1, (..., K, O, I)
    sigma = S_oo - np.swapaxes(Y, -1, -2) @ Y  # eq. 16
    sigma = 0.5 * (sigma + np.swapaxes(sigma, -1, -2))
    log_det = np.log(np.diagonal(L, axis1=-2, axis2=-1)).sum(-1)
    if mean.ndim == 2:  # shared components: (K, N, .) layout, one GEMM per component
        diff = x_in[None, :, :] - mean[:, None, in_dims]  # (K, N, I)
        mu = np.swapaxes(mean[:, None, out_dims] + diff @ np.swapaxes(A, 1, 2), 0, 1)  # eq. 15
        z = diff @ np.swapaxes(Linv, 1, 2)
        maha = np.einsum("kni,kni->nk", z, z)
    else:
        diff = x_in[:, None, :] - mean[..., in_dims]  # (N, K, I)
        mu = mean[..., out_dims] + (A @ diff[..., None])[..., 0]  # eq. 15
        z = (Linv @ diff[..., None])[..., 0]
        maha = np.einsum("nki,nki->nk", z, z)
    log_h = -0.5 * (in_dims.size * LOG_2PI + maha) - log_det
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
