"""Weighted least squares (chapter section 3.1, eq. 1-6), the functional core of LWR,
DMP and ProMP, with a thin :class:`LeastSquares` model on top.

Notation: inputs ``X`` (N, D_I) (a design matrix, e.g. :func:`polynomial_features`, eq. 3),
outputs ``Y`` (N, D_O), parameters ``A`` (D_I, D_O) with ``Y ~ X A``.

Two closed forms are offered:

- ``form="left"`` (eq. 2 left, eq. 5): ``A = (X^T W X + r I)^-1 X^T W Y``, for N >= D_I;
- ``form="right"``: ``A = X^T (W X X^T + r I)^-1 W Y``, solved in the symmetric form
  ``X^T W^1/2 (W^1/2 X X^T W^1/2 + r I)^-1 W^1/2 Y`` -- the minimum-norm (N <= D_I) or
  kernel form. Eq. (6) as printed, ``W X^T (X W X^T)^-1 X^O``, does not type-check for a
  data weighting ``W`` of size N x N; the form here is the one obtained from the left form
  by the push-through identity ``(X^T W X + r I)^-1 X^T W = X^T (W X X^T + r I)^-1 W``,
  so both forms give the same ``A`` for any ridge ``r > 0``, and for ``r = 0`` wherever
  both inverses exist. Without ridge, the right form interpolates the data exactly
  (the weights then do not matter).

The ridge ``r`` (Tikhonov term) is in units of ``W X^2`` (squared input units times weight).
"""

from __future__ import annotations

import warnings
from typing import Any, Literal

import numpy as np
from scipy.linalg import LinAlgError, cho_factor, cho_solve

from .._validation import as_array, check_count, check_finite, check_magnitude, check_real
from ..exceptions import DegenerateDataWarning, InputError
from .base import Model

Form = Literal["left", "right", "auto"]


def polynomial_features(x: np.ndarray, degree: int, center: np.ndarray | float | None = None) -> np.ndarray:
    """Polynomial design matrix (eq. 3): ``[1, x, x^2, ..., x^degree]``.

    Args:
        x: inputs, shape (N,) or (N, I). For I > 1 the powers of each input dimension are
            stacked (no cross terms): ``[1, x_1, .., x_I, x_1^2, .., x_I^2, ...]``.
        degree: polynomial degree d >= 0.
        center: optional expansion point subtracted from ``x`` first (scalar or (I,)):
            local polynomials around a basis function's centre are better conditioned.

    Returns:
        shape (N, 1 + d I).
    """
    degree = check_count(degree, "degree", minimum=0, maximum=_MAX_DEGREE)
    x = as_array(x, "x")
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2:
        raise InputError(f"x: expected shape (N,) or (N, I), got {x.shape}")
    check_finite(x, "x")
    if center is not None:
        x = x - np.asarray(center, dtype=float)
    N = x.shape[0]
    cols = [np.ones((N, 1))]
    p = np.ones_like(x)
    for _ in range(degree):
        p = p * x
        cols.append(p)
    if degree and not np.isfinite(p).all():
        raise InputError(f"x: x^{degree} leaves the float64 range (|x| up to {np.abs(x).max():.3g}); rescale the inputs")
    return np.hstack(cols)


def _check_xy(X: Any, Y: Any) -> tuple[np.ndarray, np.ndarray, bool]:
    X = as_array(X, "X")
    if X.ndim == 1:
        X = X[:, None]
    if X.ndim != 2:
        raise InputError(f"X: expected shape (N, D_I), got {X.shape}")
    Y = as_array(Y, "Y")
    vec = Y.ndim == 1
    if vec:
        Y = Y[:, None]
    if Y.ndim != 2 or Y.shape[0] != X.shape[0]:
        raise InputError(f"Y: expected shape ({X.shape[0]}, D_O), got {Y.shape}")
    for arr, name in ((X, "X"), (Y, "Y")):
        check_finite(arr, name)
        check_magnitude(arr, name)  # the normal equations hold its squares
    return X, Y, vec


def _check_weights(weights: Any, N: int) -> np.ndarray | None:
    if weights is None:
        return None
    w = as_array(weights, "weights")
    if w.shape not in ((N,), (N, N)):
        raise InputError(f"weights: expected shape ({N},) or ({N}, {N}), got {w.shape}")
    check_finite(w, "weights")
    if w.ndim == 1 and (w < 0).any():
        raise InputError(f"weights: negative weight at sample {int(np.flatnonzero(w < 0)[0])}")
    if w.ndim == 2:
        if np.abs(w - w.T).max() > 1e-10 * max(1.0, np.abs(w).max()):
            raise InputError("weights: the weighting matrix W must be symmetric")
        if np.linalg.eigvalsh(w).min() < -1e-10 * max(1.0, np.abs(w).max()):
            raise InputError("weights: the weighting matrix W must be positive semi-definite")
    return w


#: Highest polynomial degree: x**d leaves float64 beyond it for |x| > 2 (and no fit is
#: conditioned well enough to use it).
_MAX_DEGREE = 50


def _check_ridge(ridge: float) -> float:
    return check_real(ridge, "ridge")


def _spd_solve(G: np.ndarray, B: np.ndarray, what: str) -> np.ndarray:
    """Solve ``G Z = B`` for symmetric PSD ``G`` by Cholesky; least-norm fallback with a warning."""
    try:
        return cho_solve(cho_factor(G, lower=True, check_finite=False), B, check_finite=False)
    except LinAlgError:
        warnings.warn(f"{what} is singular: returning the minimum-norm solution", DegenerateDataWarning, stacklevel=3)
        return np.linalg.lstsq(G, B, rcond=None)[0]


def _sqrt_weights(w: np.ndarray) -> np.ndarray:
    """``W^1/2`` of a symmetric PSD matrix (eigendecomposition, negative round-off clipped)."""
    lam, V = np.linalg.eigh(w)
    return (V * np.sqrt(np.clip(lam, 0.0, None))) @ V.T


def weighted_least_squares(
    X: np.ndarray,
    Y: np.ndarray,
    weights: np.ndarray | None = None,
    ridge: float = 0.0,
    form: Form = "auto",
) -> np.ndarray:
    """Minimize ``(Y - X A)^T W (Y - X A) + r |A|^2`` (eq. 4) in closed form (eq. 5/6).

    Args:
        X: inputs (design matrix), shape (N, D_I) (or (N,)).
        Y: outputs, shape (N, D_O) (or (N,)).
        weights: None (W = I), a diagonal (N,) of non-negative weights, or a symmetric PSD
            (N, N) weighting matrix W.
        ridge: Tikhonov term r >= 0 (units of ``W X^2``).
        form: "left" (eq. 5), "right" (module docstring) or "auto" (left when N >= D_I).

    Returns:
        A, shape (D_I, D_O) (or (D_I,) when Y is (N,)).

    Raises:
        InputError: bad shapes, NaN, negative weights, or fewer (weighted) samples than
            parameters with ``ridge == 0`` in the left form.
    """
    X, Y, vec = _check_xy(X, Y)
    N, P = X.shape
    w = _check_weights(weights, N)
    r = _check_ridge(ridge)
    if form == "auto":
        form = "left" if N >= P else "right"
    if form == "left":
        n_eff = N if w is None else (int((w > 0).sum()) if w.ndim == 1 else int(np.linalg.matrix_rank(w)))
        if r == 0 and n_eff < P:
            raise InputError(
                f"left least squares: {n_eff} samples with positive weight for {P} parameters; "
                "add a ridge term or use form='right'"
            )
        WX = X if w is None else (X * w[:, None] if w.ndim == 1 else w @ X)
        G = X.T @ WX + r * np.eye(P)  # eq. (5)
        A = _spd_solve(G, WX.T @ Y, "X^T W X")
    elif form == "right":
        if r == 0 and N > P:
            raise InputError(f"right least squares: {N} samples for {P} parameters needs a ridge term (X X^T is singular)")
        if w is None:
            S, SY, SX = None, Y, X
        elif w.ndim == 1:
            s = np.sqrt(w)
            SY, SX = Y * s[:, None], X * s[:, None]
        else:
            S = _sqrt_weights(w)
            SY, SX = S @ Y, S @ X
        K = SX @ SX.T + r * np.eye(N)  # W^1/2 X X^T W^1/2 + r I
        A = SX.T @ _spd_solve(K, SY, "W^1/2 X X^T W^1/2")
    else:
        raise InputError(f"form must be 'left', 'right' or 'auto', got {form!r}")
    return A[:, 0] if vec else A


def parameter_covariance(
    X: np.ndarray,
    Y: np.ndarray,
    A: np.ndarray,
    weights: np.ndarray | None = None,
    ridge: float = 0.0,
    residual_scale: bool = True,
) -> np.ndarray:
    """Covariance of the estimated parameters (section 3.1: ``Sigma^A = (X^T W X)^-1``).

    With ``residual_scale`` the chapter's unit-noise expression is scaled per output by the
    residual variance ``s_o^2 = r_o^T W r_o / (N - D_I)`` (the weights read as inverse noise
    variances, as in weighted regression), which makes the result invariant to a global
    rescaling of W and gives the usual standard errors in the unweighted case.

    Args:
        X, Y, weights, ridge: as in :func:`weighted_least_squares`.
        A: parameters, shape (D_I, D_O) or (D_I,).
        residual_scale: scale by the residual variance (else return ``(X^T W X + r I)^-1``
            for every output).

    Returns:
        shape (D_O, D_I, D_I) (or (D_I, D_I) when Y is (N,)).
    """
    X, Y, vec = _check_xy(X, Y)
    N, P = X.shape
    A = np.asarray(A, dtype=float).reshape(P, -1)
    w = _check_weights(weights, N)
    r = _check_ridge(ridge)
    WX = X if w is None else (X * w[:, None] if w.ndim == 1 else w @ X)
    G = X.T @ WX + r * np.eye(P)
    C = _spd_solve(G, np.eye(P), "X^T W X")
    C = 0.5 * (C + C.T)
    out = np.broadcast_to(C, (Y.shape[1], P, P)).copy()
    if residual_scale:
        if N <= P:
            raise InputError(f"parameter_covariance: {N} samples for {P} parameters leave no residual degrees of freedom")
        R = Y - X @ A
        WR = R if w is None else (R * w[:, None] if w.ndim == 1 else w @ R)
        s2 = (R * WR).sum(axis=0) / (N - P)
        out *= s2[:, None, None]
    return out[0] if vec else out


def local_least_squares(X: np.ndarray, Y: np.ndarray, weights: np.ndarray, ridge: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """K weighted regressions at once (eq. 5 with eq. 9's diagonal ``W_k``), vectorized over k.

    Args:
        X: per-model inputs, shape (K, N, P) (local design matrices) or (N, P) shared.
        Y: outputs, shape (N, O).
        weights: shape (K, N), non-negative (column k is ``diag(W_k)``).
        ridge: Tikhonov term r >= 0.

    Returns:
        ``(A, G)``: parameters (K, P, O) and the regularized Gram matrices
        ``X_k^T W_k X_k + r I`` (K, P, P) (used by the recursive update).

    Raises:
        InputError: a model with fewer samples of positive weight than parameters and no ridge.
    """
    X = np.asarray(X, dtype=float)
    Xk = X if X.ndim == 3 else np.broadcast_to(X, (weights.shape[0],) + X.shape)
    K, N, P = Xk.shape
    WX = Xk * weights[:, :, None]
    G = np.einsum("kni,knj->kij", WX, Xk) + ridge * np.eye(P)
    B = np.einsum("kni,no->kio", WX, Y)
    if ridge == 0:
        n_eff = (weights > 1e-300).sum(axis=1)
        if (n_eff < P).any():
            k = int(np.flatnonzero(n_eff < P)[0])
            raise InputError(f"local model {k}: {n_eff[k]} samples with positive weight for {P} parameters; add a ridge term")
    try:
        L = np.linalg.cholesky(G)
        Z = np.linalg.solve(L, B)
        A = np.linalg.solve(np.swapaxes(L, 1, 2), Z)
    except np.linalg.LinAlgError:
        warnings.warn("a local Gram matrix is singular: minimum-norm solutions", DegenerateDataWarning, stacklevel=2)
        A = np.stack([np.linalg.lstsq(G[k], B[k], rcond=None)[0] for k in range(K)])
    return A, G


class LeastSquares(Model):
    """Weighted least squares model, a thin layer on :func:`weighted_least_squares`.

    Args:
        degree: None to use the inputs as the design matrix, or a polynomial degree d
            (eq. 3) of scalar/vector inputs.
        ridge: Tikhonov term r >= 0.
        form: "left", "right" or "auto".

    Attributes (after ``fit``):
        coef_: A, shape (D_I, D_O).
        covariance_: parameter covariance per output, shape (D_O, D_I, D_I) (None when
            there are no residual degrees of freedom).
    """

    def __init__(self, degree: int | None = None, ridge: float = 0.0, form: str = "auto") -> None:
        self.degree, self.ridge, self.form = degree, _check_ridge(ridge), form

    def _design(self, x: np.ndarray) -> np.ndarray:
        return as_array(x, "x") if self.degree is None else polynomial_features(x, self.degree)

    def fit(self, x: np.ndarray, y: np.ndarray, weights: np.ndarray | None = None) -> LeastSquares:
        """Fit on inputs x (N, I) (or a design matrix when ``degree`` is None) and outputs y (N, O)."""
        X = self._design(x)
        self.coef_ = weighted_least_squares(X, y, weights, self.ridge, self.form)  # type: ignore[arg-type]
        try:
            self.covariance_: np.ndarray | None = parameter_covariance(X, y, self.coef_, weights, self.ridge)
        except InputError:
            self.covariance_ = None
        self._mark_fitted()
        return self

    def predict(self, x: np.ndarray) -> np.ndarray:
        """Outputs ``X A`` at inputs x, shape (N, O) (or (N,))."""
        self._check_fitted()
        return self._design(x) @ self.coef_

    def _config(self) -> dict[str, Any]:
        return {"degree": self.degree, "ridge": self.ridge, "form": self.form}

    def _state(self) -> dict[str, np.ndarray]:
        st = {"coef": self.coef_}
        if self.covariance_ is not None:
            st["covariance"] = self.covariance_
        return st

    def _set_state(self, state: dict[str, np.ndarray]) -> None:
        self.coef_ = state["coef"]
        self.covariance_ = state.get("covariance")
