"""Locally weighted regression (chapter section 3.2, eq. 7-10), batch and recursive.

K local models, each a weighted least squares (eq. 5) on local polynomials of a chosen
degree (Fig. 2: many local lines ... one global polynomial), weighted by basis function k
(eq. 9) and blended by the same weights (eq. 10). The local polynomials are expanded around
their basis function's centre, which keeps high degrees well conditioned and does not
change the fitted function.

The recursive update is exponentially-weighted recursive least squares per local model:
with forgetting factor 1 it reproduces the batch solution of the same data and ridge, to
round-off, whatever the split of the data into batches.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import as_array, check_count, check_finite, check_magnitude
from ..exceptions import InputError
from .base import Model
from .basis import BasisFunctions, RadialBasis
from .least_squares import _check_ridge, local_least_squares, polynomial_features


class LWR(Model):
    """Locally weighted regression.

    Args:
        n_basis: number K of local models (RBFs evenly covering the input range); ignored
            when ``basis`` is given.
        degree: degree of each local polynomial (0: local constants, 1: local lines, ...).
        normalized: fit the local models with rescaled weights (eq. 8) instead of independent
            RBFs (eq. 7); predictions are blended with the rescaled weights either way.
        overlap: value of an RBF at its neighbour's centre, in (0, 1).
        ridge: Tikhonov term of each local regression (units of weight x input^2), >= 0.
            It is also the prior of the recursive update.
        input_range: ``(low, high)`` covered by the RBFs (scalar inputs); default: the range
            of the data seen by the first ``fit`` / ``partial_fit``.
        basis: a :class:`~occtrl.models.basis.BasisFunctions` to use instead (any family,
            e.g. ``RadialBasis.grid`` for vector inputs).
        intercept: include the constant term in the local polynomials. The DMP forcing
            term (eq. 12) uses ``degree=1, intercept=False, centered=False``: ``f = s F_k``.
        centered: expand the local polynomials around their basis function's centre.

    Attributes (after fitting):
        coef_: local parameters, shape (K, P, O), ``P = 1 + degree * n_in``.
        basis_: the basis functions used.
    """

    def __init__(
        self,
        n_basis: int = 10,
        degree: int = 1,
        normalized: bool = True,
        overlap: float = 0.5,
        ridge: float = 1e-9,
        input_range: tuple[float, float] | None = None,
        basis: BasisFunctions | None = None,
        intercept: bool = True,
        centered: bool = True,
    ) -> None:
        degree = check_count(degree, "degree", minimum=0)
        if not intercept and degree == 0:
            raise InputError("LWR: degree 0 without intercept has no parameter")
        self.intercept, self.centered = bool(intercept), bool(centered)
        self.n_basis, self.degree, self.normalized = check_count(n_basis, "n_basis"), degree, bool(normalized)
        self.overlap, self.ridge = float(overlap), _check_ridge(ridge)
        self.input_range = None if input_range is None else (float(input_range[0]), float(input_range[1]))
        self.basis = basis
        self.basis_: BasisFunctions | None = basis

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _xy(x: Any, y: Any) -> tuple[np.ndarray, np.ndarray, bool]:
        x = as_array(x, "x")
        if x.ndim == 1:
            x = x[:, None]
        y = as_array(y, "y")
        vec = y.ndim == 1
        if vec:
            y = y[:, None]
        if x.ndim != 2 or y.ndim != 2 or x.shape[0] != y.shape[0]:
            raise InputError(f"LWR: x {x.shape} and y {y.shape} must be (N, I) and (N, O) with the same N")
        for arr, name in ((x, "x"), (y, "y")):
            check_finite(arr, name)
            check_magnitude(arr, name)
        return x, y, vec

    def _make_basis(self, x: np.ndarray) -> BasisFunctions:
        if self.basis is not None:
            return self.basis
        if x.shape[1] != 1:
            raise InputError("LWR: vector inputs need an explicit basis (e.g. RadialBasis.grid)")
        low, high = self.input_range if self.input_range is not None else (float(x.min()), float(x.max()))
        if not high > low:
            raise InputError(f"LWR: the input range [{low}, {high}] is empty; give input_range")
        return RadialBasis.cover(self.n_basis, low, high, self.overlap, normalized=self.normalized)

    def _centers(self) -> np.ndarray | None:
        c = getattr(self.basis_, "centers", None)
        return None if c is None else np.asarray(c, dtype=float).reshape(self.basis_.n_basis, -1)  # type: ignore[union-attr]

    def _local_design(self, x: np.ndarray) -> np.ndarray:
        """Local polynomial design matrices around each centre, shape (K, N, P)."""
        c = self._centers() if self.centered else None
        K = self.basis_.n_basis  # type: ignore[union-attr]
        first = 0 if self.intercept else 1
        if c is None:
            X = polynomial_features(x, self.degree)[:, first:]
            return np.broadcast_to(X, (K,) + X.shape)
        return np.stack([polynomial_features(x, self.degree, center=c[k])[:, first:] for k in range(K)])

    def _weights(self, x: np.ndarray) -> np.ndarray:
        return self.basis_(x).T  # type: ignore[misc]  # (K, N): the diagonals of W_k, eq. (9)

    def _blend_weights(self, x: np.ndarray) -> np.ndarray:
        """Weights of eq. (10): independent RBFs fit the local models, but their predictions
        are blended with the rescaled weights (eq. 8) so that the blend sums to one."""
        b = self.basis_
        if isinstance(b, RadialBasis) and not b.normalized:
            b = RadialBasis(b.centers, b.widths, normalized=True)
        return b(x).T  # type: ignore[misc]

    # ------------------------------------------------------------------ batch
    def fit(self, x: np.ndarray, y: np.ndarray) -> LWR:
        """Batch fit: K weighted least squares (eq. 5 with W_k of eq. 9).

        Args:
            x: inputs, shape (N,) or (N, I).
            y: outputs, shape (N,) or (N, O).
        """
        x, y, vec = self._xy(x, y)
        self.basis_ = self._make_basis(x)
        Xk = self._local_design(x)
        W = self._weights(x)
        self.coef_, G = local_least_squares(Xk, y, W, self.ridge)
        # keep the recursive state, so that partial_fit continues from the batch result
        self._P = np.linalg.inv(G)
        self._P = 0.5 * (self._P + np.swapaxes(self._P, 1, 2))
        self._vec = vec
        self._mark_fitted()
        return self

    # ------------------------------------------------------------------ recursive
    def partial_fit(self, x: np.ndarray, y: np.ndarray, forgetting: float = 1.0) -> LWR:
        """Recursive (online) update with the samples ``(x_n, y_n)`` in order.

        Per local model k, weighted recursive least squares with forgetting factor
        ``l_k = lam^w`` (w: the sample's weight in model k, so a model forgets only the
        data it is given): ``g = w P x / (l_k + w x^T P x)``, ``A += g (y - x^T A)``,
        ``P = (P - g x^T P) / l_k``, starting from ``P = I / ridge`` (the ridge prior).
        With ``lam = 1`` the result equals :meth:`fit` on all the data seen so far; with
        ``lam < 1`` it equals the batch fit in which sample n of model k is down-weighted by
        ``lam^(sum of model k's weights of the later samples)``.

        Args:
            x: inputs, shape (N,) or (N, I); y: outputs, shape (N,) or (N, O).
            forgetting: factor lam in (0, 1].
        """
        if not 0.0 < forgetting <= 1.0:
            raise InputError(f"forgetting factor must be in (0, 1], got {forgetting}")
        x, y, vec = self._xy(x, y)
        if not self._fitted:
            if self.ridge <= 0:
                raise InputError("LWR.partial_fit needs ridge > 0 (it is the initial P = I / ridge)")
            if self.basis is None and self.input_range is None:
                raise InputError("LWR.partial_fit from scratch needs input_range (or a basis) to place the RBFs")
            self.basis_ = self._make_basis(x)
            K, P, O = self.basis_.n_basis, int(self.intercept) + self.degree * x.shape[1], y.shape[1]
            self.coef_ = np.zeros((K, P, O))
            self._P = np.broadcast_to(np.eye(P) / self.ridge, (K, P, P)).copy()
            self._vec = vec
        Xk = self._local_design(x)  # (K, N, P)
        W = self._weights(x)  # (K, N)
        A, Pm = self.coef_, self._P
        # a model forgets in proportion to the weight of the sample it receives (lam^w_k):
        # models far from the data keep their memory instead of letting P blow up
        LAM = float(forgetting) ** W
        for n in range(x.shape[0]):  # sequential by nature; vectorized over the K models
            xn = Xk[:, n, :]  # (K, P)
            Px = np.einsum("kij,kj->ki", Pm, xn)
            w, lam = W[:, n], LAM[:, n]
            g = (w / (lam + w * np.einsum("ki,ki->k", xn, Px)))[:, None] * Px  # (K, P)
            e = y[n][None, :] - np.einsum("ki,kio->ko", xn, A)  # (K, O)
            A = A + g[:, :, None] * e[:, None, :]
            Pm = (Pm - g[:, :, None] * Px[:, None, :]) / lam[:, None, None]
        self.coef_, self._P = A, 0.5 * (Pm + np.swapaxes(Pm, 1, 2))
        self._mark_fitted()
        return self

    # ------------------------------------------------------------------ prediction
    def predict(self, x: np.ndarray) -> np.ndarray:
        """Blend of the local models, eq. (10): ``sum_k W_k X_k A_k`` with rescaled W_k.

        Args:
            x: inputs, shape (N,) or (N, I).

        Returns:
            shape (N, O) (or (N,) if fitted on a vector y).
        """
        self._check_fitted()
        x = as_array(x, "x")
        if x.ndim == 1:
            x = x[:, None]
        check_finite(x, "x")
        check_magnitude(x, "x")
        Xk = self._local_design(x)
        W = self._blend_weights(x)
        out = np.einsum("kn,kni,kio->no", W, Xk, self.coef_)
        return out[:, 0] if self._vec else out

    def local_predictions(self, x: np.ndarray) -> np.ndarray:
        """Each local model's prediction ``X_k A_k`` (Fig. 2's local lines), shape (K, N, O)."""
        self._check_fitted()
        x = as_array(x, "x")
        if x.ndim == 1:
            x = x[:, None]
        return np.einsum("kni,kio->kno", self._local_design(x), self.coef_)

    # ------------------------------------------------------------------ persistence
    def _config(self) -> dict[str, Any]:
        return {
            "n_basis": self.n_basis,
            "degree": self.degree,
            "normalized": self.normalized,
            "overlap": self.overlap,
            "ridge": self.ridge,
            "input_range": self.input_range,
            "intercept": self.intercept,
            "centered": self.centered,
        }

    def _state(self) -> dict[str, np.ndarray]:
        if not isinstance(self.basis_, RadialBasis):
            raise InputError("LWR.save supports radial bases only")
        c = self._centers()
        return {"coef": self.coef_, "P": self._P, "centers": c, "widths": self.basis_.widths,
                "normalized": np.array(self.basis_.normalized), "vec": np.array(self._vec)}

    def _set_state(self, state: dict[str, np.ndarray]) -> None:
        self.coef_, self._P, self._vec = state["coef"], state["P"], bool(state["vec"])
        self.basis_ = RadialBasis(state["centers"], state["widths"], bool(state["normalized"]))

    def _size(self) -> str:
        return f"K={self.coef_.shape[0]}, P={self.coef_.shape[1]}, O={self.coef_.shape[2]}"
