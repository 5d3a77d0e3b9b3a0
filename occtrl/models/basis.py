"""Basis functions shared by LWR, DMP, ProMP (chapter sections 3.2, 3.3, 3.6.1).

One implementation of each family, evaluated on a batch of inputs as a design matrix
``Phi`` of shape (N, K) (N inputs, K basis functions), with the first derivative with
respect to a scalar input where the models need it (ProMP velocities):

- :class:`RadialBasis`: radial basis functions (eq. 7), optionally rescaled so that they
  sum to one at every input (eq. 8); scalar or vector inputs.
- :class:`PeriodicRadialBasis`: von Mises bumps on an angle, the periodic counterpart used
  by rhythmic DMPs.
- :class:`BernsteinBasis`: Bernstein polynomials on an interval (a partition of unity).
- :class:`FourierBasis`: ``[1, cos, sin, cos 2, sin 2, ...]`` with a given period.

Every class has a ``cover`` constructor that places the functions over an input range.
Widths are standard deviations in the units of the input; a zero, negative or non-finite
width raises :class:`~occtrl.exceptions.InputError`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from math import comb

import numpy as np

from .._validation import as_array, check_count, check_finite, check_real
from ..exceptions import InputError


def _inputs(x: np.ndarray, n_in: int, name: str = "x") -> np.ndarray:
    """Read inputs as (N, n_in): a scalar or (N,) is N scalar inputs when ``n_in == 1``."""
    arr = as_array(x, name)
    if arr.ndim == 0:
        arr = arr[None]
    if arr.ndim == 1:
        arr = arr[:, None] if n_in == 1 else arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != n_in:
        raise InputError(f"{name}: expected shape (N, {n_in}), got {np.shape(x)}")
    check_finite(arr, name)
    return arr


def _softmax_rows(log_phi: np.ndarray) -> np.ndarray:
    """Rescale exp(log_phi) to unit row sums in the log domain: no 0/0 far from every centre."""
    e = log_phi - log_phi.max(axis=1, keepdims=True)
    np.exp(e, out=e)
    e /= e.sum(axis=1, keepdims=True)
    return e


def widths_from_overlap(centers: np.ndarray, overlap: float) -> np.ndarray:
    """Standard deviations such that a bump equals ``overlap`` at its neighbour's centre.

    With ``exp(-d^2 / (2 sigma^2)) = overlap`` for the distance ``d`` to the next centre
    (the previous one for the last centre).

    Args:
        centers: sorted scalar centres, shape (K,), K >= 2.
        overlap: value in (0, 1).

    Returns:
        widths, shape (K,), in the units of the centres.
    """
    if not 0.0 < overlap < 1.0:
        raise InputError(f"overlap must be in (0, 1), got {overlap}")
    c = np.asarray(centers, dtype=float)
    if c.size < 2:
        raise InputError("widths_from_overlap needs at least 2 centres")
    d = np.abs(np.diff(c))
    d = np.append(d, d[-1])
    return d / np.sqrt(-2.0 * np.log(overlap))


class BasisFunctions(ABC):
    """A family of K basis functions of an input of dimension ``n_in``."""

    n_in: int = 1

    @property
    @abstractmethod
    def n_basis(self) -> int:
        """Number K of basis functions."""

    @abstractmethod
    def _eval(self, x: np.ndarray) -> np.ndarray: ...

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Design matrix ``Phi[n, k] = phi_k(x_n)``.

        Args:
            x: inputs, shape (N,) for scalar inputs or (N, n_in).

        Returns:
            shape (N, K).
        """
        return self._eval(_inputs(x, self.n_in))

    def derivative(self, x: np.ndarray) -> np.ndarray:
        """``d phi_k / dx`` at scalar inputs, shape (N, K) (per unit of the input)."""
        if self.n_in != 1:
            raise InputError(f"{type(self).__name__}: derivatives are defined for scalar inputs only")
        return self._deriv(_inputs(x, 1)[:, 0])

    def _deriv(self, x: np.ndarray) -> np.ndarray:
        raise NotImplementedError(f"{type(self).__name__} has no derivative")

    def __repr__(self) -> str:
        return f"{type(self).__name__}(n_basis={self.n_basis})"


class RadialBasis(BasisFunctions):
    """Radial basis functions (eq. 7), optionally rescaled (eq. 8).

    ``phi~_k(x) = exp(-1/2 (x - mu_k)^T Sigma_k^-1 (x - mu_k))`` with
    ``Sigma_k = diag(widths_k^2)``; ``normalized=True`` divides by the sum over k (eq. 8),
    computed in the log domain so that inputs far from every centre still give finite values.

    Args:
        centers: shape (K,) for scalar inputs or (K, n_in).
        widths: standard deviations in input units: a scalar, shape (K,), or (K, n_in).
        normalized: rescale to a partition of unity (eq. 8).

    Raises:
        InputError: non-positive or non-finite widths, NaN centres, shape mismatch.
    """

    def __init__(self, centers: np.ndarray, widths: float | np.ndarray, normalized: bool = False) -> None:
        c = as_array(centers, "centers")
        if c.ndim == 1:
            c = c[:, None]
        if c.ndim != 2 or c.shape[0] < 1:
            raise InputError(f"centers: expected shape (K,) or (K, n_in), got {np.shape(centers)}")
        check_finite(c, "centers")
        K, n_in = c.shape
        w = as_array(widths, "widths")
        try:
            w = np.broadcast_to(w.reshape(-1, 1) if w.ndim == 1 and w.size == K else w, (K, n_in)).copy()
        except ValueError:
            raise InputError(f"widths: shape {np.shape(widths)} does not match {K} centres of dimension {n_in}") from None
        bad = ~(np.isfinite(w) & (w > 0))
        if bad.any():
            k = int(np.argwhere(bad)[0][0])
            raise InputError(f"widths: basis function {k} has width {w[k].tolist()}; widths must be positive and finite")
        self.centers, self.widths, self.normalized = c, w, bool(normalized)
        self.n_in = n_in

    @classmethod
    def cover(
        cls,
        n_basis: int,
        low: float = 0.0,
        high: float = 1.0,
        overlap: float = 0.5,
        width: float | None = None,
        normalized: bool = False,
    ) -> RadialBasis:
        """K scalar RBFs with centres evenly spread over ``[low, high]`` (ends included).

        Args:
            n_basis: K >= 1.
            low, high: input range (``high > low``).
            overlap: value of a bump at its neighbour's centre, in (0, 1); ignored if ``width``.
            width: common standard deviation in input units (default: from ``overlap``; with
                K = 1, the range width).
            normalized: rescaled form (eq. 8).
        """
        K = _check_count(n_basis)
        low, high = check_real(low, "cover: low", minimum=-np.inf), check_real(high, "cover: high", minimum=-np.inf)
        if not high > low:
            raise InputError(f"cover: need a finite range with high > low, got [{low}, {high}]")
        centers = np.linspace(low, high, K) if K > 1 else np.array([0.5 * (low + high)])
        if width is None:
            width = (high - low) / (K - 1) / np.sqrt(-2.0 * np.log(_check_overlap(overlap))) if K > 1 else high - low
        return cls(centers, width, normalized)

    @classmethod
    def grid(
        cls,
        n_per_dim: int | list[int],
        low: np.ndarray,
        high: np.ndarray,
        overlap: float = 0.5,
        normalized: bool = False,
    ) -> RadialBasis:
        """RBFs on a regular grid over the box ``[low, high]`` (vector inputs), one width per axis."""
        low = as_array(low, "low", ndim=1)
        high = as_array(high, "high", ndim=1)
        n = np.broadcast_to(np.asarray(n_per_dim, dtype=int), low.shape)
        axes = [cls.cover(int(k), lo, hi, overlap) for k, lo, hi in zip(n, low, high)]
        mesh = np.meshgrid(*[a.centers[:, 0] for a in axes], indexing="ij")
        centers = np.column_stack([m.ravel() for m in mesh])
        widths = np.array([a.widths[0, 0] for a in axes])
        return cls(centers, widths, normalized)

    @property
    def n_basis(self) -> int:
        return self.centers.shape[0]

    def _log_unnormalized(self, x: np.ndarray) -> np.ndarray:
        if self.n_in == 1:  # the common case, without the (N, K, 1) temporary
            z = (x - self.centers[:, 0]) / self.widths[:, 0]
            z *= z
            z *= -0.5
            return z
        z = (x[:, None, :] - self.centers[None]) / self.widths[None]
        return -0.5 * np.einsum("nki,nki->nk", z, z)

    def _eval(self, x: np.ndarray) -> np.ndarray:
        lp = self._log_unnormalized(x)  # eq. (7) in log form
        return _softmax_rows(lp) if self.normalized else np.exp(lp)  # eq. (8)

    def _deriv(self, x: np.ndarray) -> np.ndarray:
        c, w2 = self.centers[:, 0], self.widths[:, 0] ** 2
        g = -(x[:, None] - c[None]) / w2[None]  # d log phi~_k / dx
        if not self.normalized:
            return np.exp(self._log_unnormalized(x[:, None])) * g
        phi = _softmax_rows(self._log_unnormalized(x[:, None]))
        # d/dx (phi~_k / sum phi~) = phi_k (g_k - sum_i phi_i g_i)
        return phi * (g - (phi * g).sum(axis=1, keepdims=True))

    def __repr__(self) -> str:
        return f"RadialBasis(n_basis={self.n_basis}, n_in={self.n_in}, normalized={self.normalized})"


class PeriodicRadialBasis(BasisFunctions):
    """Von Mises bumps ``exp((cos(x - mu_k) - 1) / width_k^2)`` on an angle x in radians.

    For small widths a bump is a Gaussian of standard deviation ``width`` (rad). Optionally
    rescaled to a partition of unity as eq. (8).
    """

    def __init__(self, centers: np.ndarray, widths: float | np.ndarray, normalized: bool = True) -> None:
        c = as_array(centers, "centers", ndim=1)
        check_finite(c, "centers")
        w = np.broadcast_to(as_array(widths, "widths"), c.shape).copy()
        bad = ~(np.isfinite(w) & (w > 0))
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise InputError(f"widths: basis function {k} has width {w[k]}; widths must be positive and finite")
        self.centers, self.widths, self.normalized = c, w, bool(normalized)

    @classmethod
    def cover(cls, n_basis: int, overlap: float = 0.5, width: float | None = None, normalized: bool = True) -> PeriodicRadialBasis:
        """K bumps evenly spaced on ``[0, 2 pi)``; width from the neighbour ``overlap``."""
        K = _check_count(n_basis)
        centers = 2.0 * np.pi * np.arange(K) / K
        if width is None:
            # (cos d - 1) / w^2 = log(overlap) at the neighbour distance d = 2 pi / K
            width = np.sqrt((1.0 - np.cos(2.0 * np.pi / K)) / -np.log(_check_overlap(overlap))) if K > 1 else 1.0
        return cls(centers, width, normalized)

    @property
    def n_basis(self) -> int:
        return self.centers.size

    def _log(self, x: np.ndarray) -> np.ndarray:
        return (np.cos(x - self.centers[None]) - 1.0) / self.widths[None] ** 2

    def _eval(self, x: np.ndarray) -> np.ndarray:
        lp = self._log(x)
        return _softmax_rows(lp) if self.normalized else np.exp(lp)

    def _deriv(self, x: np.ndarray) -> np.ndarray:
        lp = self._log(x[:, None])
        g = -np.sin(x[:, None] - self.centers[None]) / self.widths[None] ** 2
        if not self.normalized:
            return np.exp(lp) * g
        phi = _softmax_rows(lp)
        return phi * (g - (phi * g).sum(axis=1, keepdims=True))


class BernsteinBasis(BasisFunctions):
    """Bernstein polynomials ``C(n, k) u^k (1 - u)^(n - k)``, ``u = (x - low) / (high - low)``.

    K = degree + 1 functions, a partition of unity on the interval (global support:
    the other end of Fig. 2's spectrum from narrow RBFs).
    """

    def __init__(self, n_basis: int, low: float = 0.0, high: float = 1.0) -> None:
        self._K = _check_count(n_basis)
        if not (np.isfinite(low) and np.isfinite(high) and high > low):
            raise InputError(f"BernsteinBasis: need a finite range with high > low, got [{low}, {high}]")
        self.low, self.high = float(low), float(high)

    @classmethod
    def cover(cls, n_basis: int, low: float = 0.0, high: float = 1.0) -> BernsteinBasis:
        """K Bernstein polynomials on ``[low, high]``."""
        return cls(n_basis, low, high)

    @property
    def n_basis(self) -> int:
        return self._K

    @staticmethod
    def _bern(u: np.ndarray, n: int) -> np.ndarray:
        k = np.arange(n + 1)
        binom = np.array([comb(n, j) for j in k], dtype=float)
        return binom[None] * u[:, None] ** k[None] * (1.0 - u[:, None]) ** (n - k)[None]

    def _eval(self, x: np.ndarray) -> np.ndarray:
        u = (x[:, 0] - self.low) / (self.high - self.low)
        return self._bern(u, self._K - 1)

    def _deriv(self, x: np.ndarray) -> np.ndarray:
        n = self._K - 1
        u = (x - self.low) / (self.high - self.low)
        if n == 0:
            return np.zeros((x.size, 1))
        b = self._bern(u, n - 1)  # (N, n)
        lower = np.pad(b, ((0, 0), (1, 0)))  # b_{k-1, n-1}
        upper = np.pad(b, ((0, 0), (0, 1)))  # b_{k, n-1}
        return n * (lower - upper) / (self.high - self.low)


class FourierBasis(BasisFunctions):
    """``[1, cos(w x), sin(w x), cos(2 w x), sin(2 w x), ...]`` truncated to K terms,
    ``w = 2 pi / period``; ``cover(K, low, high)`` takes the period ``high - low``."""

    def __init__(self, n_basis: int, period: float = 1.0, offset: float = 0.0) -> None:
        self._K = _check_count(n_basis)
        if not (np.isfinite(period) and period > 0):
            raise InputError(f"FourierBasis: period must be positive and finite, got {period}")
        self.period, self.offset = float(period), float(offset)
        j = np.arange(self._K)
        self._freq = 2.0 * np.pi / self.period * ((j + 1) // 2)  # harmonic of each column
        self._is_sin = (j % 2) == 0
        self._is_sin[0] = False

    @classmethod
    def cover(cls, n_basis: int, low: float = 0.0, high: float = 1.0) -> FourierBasis:  # type: ignore[override]
        if not (np.isfinite(low) and np.isfinite(high) and high > low):
            raise InputError(f"FourierBasis: need a finite range with high > low, got [{low}, {high}]")
        return cls(n_basis, high - low, low)

    @property
    def n_basis(self) -> int:
        return self._K

    def _eval(self, x: np.ndarray) -> np.ndarray:
        a = (x[:, 0:1] - self.offset) * self._freq[None]
        return np.where(self._is_sin[None], np.sin(a), np.cos(a))

    def _deriv(self, x: np.ndarray) -> np.ndarray:
        a = (x[:, None] - self.offset) * self._freq[None]
        return np.where(self._is_sin[None], np.cos(a), -np.sin(a)) * self._freq[None]


def _check_count(n: int) -> int:
    return check_count(n, "n_basis")


def _check_overlap(overlap: float) -> float:
    if not 0.0 < overlap < 1.0:
        raise InputError(f"overlap must be in (0, 1), got {overlap}")
    return float(overlap)
