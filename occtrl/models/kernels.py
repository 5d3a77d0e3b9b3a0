"""Covariance functions (kernels) of Gaussian processes (chapter section 3.5, eq. 20, 24).

A kernel ``k(x_i, x_j)`` fills the Gram matrix ``K`` of eq. (20). Leaves:

=================  ===================================================================
:class:`RBF`       ``exp(-|x_i - x_j|^2 / (2 l^2))`` (eq. 24 with ``Theta_2 = 2 l^2``),
                   isotropic or one length scale per input dimension (ARD)
:class:`Periodic`  ``exp(-2 sin^2(pi |x_i - x_j| / p) / l^2)`` (exp-sine-squared)
:class:`White`     ``sigma^2 delta_ij`` (eq. 24's ``Theta_3``: noise on the observations)
:class:`Constant`  ``c`` (an output scale when multiplied: eq. 24's ``Theta_1``)
=================  ===================================================================

and their sums ``k1 + k2`` and products ``k1 * k2`` (a number stands for a
:class:`Constant`), e.g. ``Constant(1.0) * RBF(0.3) + White(1e-2)`` is eq. (24).

Hyperparameters are positive; the optimizer sees them in log space, ``theta = log(value)``,
and every kernel returns the analytic gradient ``dK / dtheta`` of shape (p, N, N) (p free
hyperparameters first). A hyperparameter with ``bounds="fixed"`` is not in ``theta``.

Internally a symmetric Gram matrix is kept *condensed*: its strict upper triangle as a
vector of ``N (N - 1) / 2`` entries (``scipy.spatial.distance.pdist`` order) and its
diagonal, and so are the gradients. Every elementwise operation then runs on half the
entries, and the likelihood gradient is ``2 dK_off @ W_off + dK_diag @ W_diag``.
The semantics (values, bounds, ``White`` only on the diagonal of ``k(X)``) follow
scikit-learn's ``gaussian_process.kernels`` so that results can be compared one to one.
"""

from __future__ import annotations

import abc
import json
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial.distance import cdist, pdist, squareform

from .._validation import as_array, check_finite
from ..exceptions import InputError

#: Default bounds of a hyperparameter (in its own units; log space uses their logs).
DEFAULT_BOUNDS = (1e-5, 1e5)

Bounds = tuple[float, float] | str


@dataclass(frozen=True)
class Hyperparameter:
    """One positive hyperparameter of a kernel (a scalar, or a vector for ARD length scales).

    Attributes:
        name: name, prefixed by ``k1__``/``k2__`` inside sums and products.
        value: current value(s), shape (k,), > 0.
        bounds: (low, high) in the hyperparameter's units, or None when fixed.
    """

    name: str
    value: np.ndarray
    bounds: tuple[float, float] | None

    @property
    def fixed(self) -> bool:
        """True when excluded from optimization."""
        return self.bounds is None


def _check_bounds(bounds: Bounds, name: str) -> tuple[float, float] | None:
    if isinstance(bounds, str):
        if bounds != "fixed":
            raise InputError(f"{name}_bounds: expected (low, high) or 'fixed', got {bounds!r}")
        return None
    lo, hi = (float(b) for b in bounds)
    if not (0 < lo <= hi < np.inf):
        raise InputError(f"{name}_bounds: need 0 < low <= high < inf, got {bounds!r}")
    return (lo, hi)


def _positive(value: Any, name: str) -> np.ndarray:
    v = np.atleast_1d(as_array(value, name))
    if v.ndim != 1 or v.size == 0 or not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise InputError(f"{name}: must be positive and finite, got {value!r}")
    return v


def _as_inputs(X: Any, name: str = "X") -> np.ndarray:
    X = as_array(X, name)
    if X.ndim == 1:
        X = X[:, None]
    if X.ndim != 2:
        raise InputError(f"{name}: expected shape (N, D) or (N,), got {X.shape}")
    check_finite(X, name)
    return X


def _full(off: np.ndarray, diag: np.ndarray) -> np.ndarray:
    K = squareform(off, checks=False) if off.size else np.zeros((diag.size, diag.size))
    K[np.diag_indices_from(K)] = diag
    return K


@dataclass(frozen=True)
class Gram:
    """A symmetric Gram matrix in condensed form.

    Attributes:
        off: strict upper triangle, shape (N (N - 1) / 2,), ``pdist`` order.
        diag: diagonal, shape (N,).
        d_off, d_diag: their derivatives w.r.t. the log-hyperparameters, shapes (p, N (N - 1) / 2)
            and (p, N); None when not asked for.
    """

    off: np.ndarray
    diag: np.ndarray
    d_off: np.ndarray | None = None
    d_diag: np.ndarray | None = None

    def full(self) -> np.ndarray:
        """The (N, N) matrix."""
        return _full(self.off, self.diag)


class Kernel(abc.ABC):
    """Abstract covariance function ``k(x_i, x_j)``; see the module docstring."""

    # ------------------------------------------------------------------ hyperparameters
    @property
    @abc.abstractmethod
    def hyperparameters(self) -> list[Hyperparameter]:
        """All hyperparameters, free and fixed, in a fixed order."""

    @abc.abstractmethod
    def _with_values(self, values: list[np.ndarray]) -> Kernel:
        """Copy with new values, one array per entry of :attr:`hyperparameters`."""

    @property
    def theta(self) -> np.ndarray:
        """Free hyperparameters in log space, shape (p,)."""
        free = [np.log(h.value) for h in self.hyperparameters if not h.fixed]
        return np.concatenate(free) if free else np.zeros(0)

    @property
    def bounds(self) -> np.ndarray:
        """Log-space bounds of :attr:`theta`, shape (p, 2)."""
        rows = [np.tile(np.log(h.bounds), (h.value.size, 1)) for h in self.hyperparameters if not h.fixed]
        return np.vstack(rows) if rows else np.zeros((0, 2))

    @property
    def n_dims(self) -> int:
        """Number p of free (log-space) hyperparameters."""
        return sum(h.value.size for h in self.hyperparameters if not h.fixed)

    @property
    def theta_names(self) -> list[str]:
        """Name of each entry of :attr:`theta` (vector hyperparameters get ``[i]``)."""
        names: list[str] = []
        for h in self.hyperparameters:
            if not h.fixed:
                names += [h.name] if h.value.size == 1 else [f"{h.name}[{i}]" for i in range(h.value.size)]
        return names

    def clone_with_theta(self, theta: np.ndarray) -> Kernel:
        """Copy with the free hyperparameters set to ``exp(theta)``.

        Args:
            theta: log-space values, shape (p,).
        """
        theta = np.asarray(theta, dtype=float).ravel()
        if theta.size != self.n_dims:
            raise InputError(f"theta: expected {self.n_dims} values, got {theta.size}")
        values, i = [], 0
        for h in self.hyperparameters:
            if h.fixed:
                values.append(h.value)
            else:
                values.append(np.exp(theta[i : i + h.value.size]))
                i += h.value.size
        return self._with_values(values)

    def _free_mask(self) -> np.ndarray:
        return np.concatenate(
            [np.full(h.value.size, not h.fixed) for h in self.hyperparameters]
        ) if self.hyperparameters else np.zeros(0, bool)

    # ------------------------------------------------------------------ evaluation
    @abc.abstractmethod
    def _cross(self, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
        """``K(X, Y)``, shape (N, M)."""

    @abc.abstractmethod
    def _gram(self, X: np.ndarray, eval_gradient: bool) -> Gram:
        """Condensed ``K(X)`` and, if asked, its gradient w.r.t. the logs of *all*
        hyperparameter entries, free and fixed (see :class:`Gram`)."""

    def gram(self, X: np.ndarray, eval_gradient: bool = False) -> Gram:
        """Condensed ``K(X)`` (and gradient w.r.t. the free ``theta``); see :class:`Gram`.

        Args:
            X: inputs, shape (N, D) or (N,).
        """
        g = self._gram(_as_inputs(X), eval_gradient)
        if eval_gradient:
            mask = self._free_mask()
            if not mask.all():
                g = Gram(g.off, g.diag, g.d_off[mask], g.d_diag[mask])
        return g

    def __call__(
        self, X: np.ndarray, Y: np.ndarray | None = None, eval_gradient: bool = False
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Gram matrix ``K(X, Y)`` (eq. 20).

        Args:
            X: inputs, shape (N, D) (or (N,) for D = 1).
            Y: second inputs, shape (M, D); None means ``Y = X`` (and includes ``White``).
            eval_gradient: also return ``dK/dtheta`` (only with ``Y is None``).

        Returns:
            ``K`` of shape (N, M), and with ``eval_gradient`` the gradient w.r.t. the free
            log-hyperparameters, shape (p, N, N).
        """
        X = _as_inputs(X)
        Yv = None if Y is None else _as_inputs(Y, "Y")
        if Yv is not None and Yv.shape[1] != X.shape[1]:
            raise InputError(f"Y: {Yv.shape[1]} input dimensions, X has {X.shape[1]}")
        if eval_gradient and Yv is not None:
            raise InputError("eval_gradient is only defined for Y=None")
        if Yv is not None:
            return self._cross(X, Yv)
        g = self.gram(X, eval_gradient)
        K = g.full()
        if not eval_gradient:
            return K
        dK = np.stack([_full(o, d) for o, d in zip(g.d_off, g.d_diag)]) if g.d_off.shape[0] else np.zeros((0,) + K.shape)
        return K, dK

    @abc.abstractmethod
    def diag(self, X: np.ndarray) -> np.ndarray:
        """``k(x_i, x_i)`` for each row of X, shape (N,) (cheaper than ``np.diag(k(X))``)."""

    # ------------------------------------------------------------------ algebra
    def __add__(self, other: Kernel | float) -> Kernel:
        return Sum(self, _kernel_or_constant(other))

    def __radd__(self, other: Kernel | float) -> Kernel:
        return Sum(_kernel_or_constant(other), self)

    def __mul__(self, other: Kernel | float) -> Kernel:
        return Product(self, _kernel_or_constant(other))

    def __rmul__(self, other: Kernel | float) -> Kernel:
        return Product(_kernel_or_constant(other), self)

    # ------------------------------------------------------------------ serialization
    @abc.abstractmethod
    def spec(self) -> dict[str, Any]:
        """JSON-serializable description; :func:`kernel_from_spec` rebuilds the kernel."""

    def to_json(self) -> str:
        """:meth:`spec` as a JSON string."""
        return json.dumps(self.spec())


def _kernel_or_constant(k: Kernel | float) -> Kernel:
    if isinstance(k, Kernel):
        return k
    if isinstance(k, (int, float, np.floating, np.integer)):
        return Constant(float(k))
    raise InputError(f"cannot combine a kernel with {type(k).__name__}")


class _Leaf(Kernel):
    """A kernel with named hyperparameters ``_names``: values in ``_p``, bounds in ``_b``."""

    _names: tuple[str, ...] = ()

    def __init__(self, **params: tuple[Any, Bounds]) -> None:
        self._p: dict[str, np.ndarray] = {}
        self._b: dict[str, tuple[float, float] | None] = {}
        for name, (value, bounds) in params.items():
            self._p[name] = _positive(value, name)
            self._b[name] = _check_bounds(bounds, name)

    @property
    def hyperparameters(self) -> list[Hyperparameter]:
        return [
            Hyperparameter(n, self._p[n].copy(), self._b[n])
            for n in self._names
        ]

    def _with_values(self, values: list[np.ndarray]) -> Kernel:
        new = object.__new__(type(self))
        new._p = {n: np.array(v, dtype=float) for n, v in zip(self._names, values)}
        new._b = dict(self._b)
        return new

    def _get(self, name: str) -> float | np.ndarray:
        v = self._p[name]
        return float(v[0]) if v.size == 1 else v.copy()

    def spec(self) -> dict[str, Any]:
        out: dict[str, Any] = {"type": type(self).__name__}
        for n in self._names:
            v = self._p[n]
            b = self._b[n]
            out[n] = float(v[0]) if v.size == 1 else v.tolist()
            out[n + "_bounds"] = "fixed" if b is None else list(b)
        return out

    def __repr__(self) -> str:
        def fmt(v: np.ndarray) -> str:
            return f"{v[0]:.4g}" if v.size == 1 else "[" + ", ".join(f"{x:.4g}" for x in v) + "]"

        args = ", ".join(f"{n}={fmt(self._p[n])}" for n in self._names)
        return f"{type(self).__name__}({args})"


class Constant(_Leaf):
    """``k(x_i, x_j) = c``: an output scale when multiplied (eq. 24's ``Theta_1``).

    Args:
        value: the constant ``c`` (squared units of the outputs), > 0.
        value_bounds: (low, high) for optimization, or "fixed".
    """

    _names = ("value",)

    def __init__(self, value: float = 1.0, value_bounds: Bounds = DEFAULT_BOUNDS) -> None:
        super().__init__(value=(value, value_bounds))
        if self._p["value"].size != 1:
            raise InputError("Constant: value must be a scalar")

    @property
    def value(self) -> float:
        """The constant ``c``."""
        return float(self._p["value"][0])

    def _cross(self, X, Y):
        return np.full((X.shape[0], Y.shape[0]), self.value)

    def _gram(self, X, eval_gradient):
        n = X.shape[0]
        off, diag = np.full(n * (n - 1) // 2, self.value), np.full(n, self.value)
        if not eval_gradient:
            return Gram(off, diag)
        return Gram(off, diag, off[None], diag[None])  # dc/dlog c = c

    def diag(self, X: np.ndarray) -> np.ndarray:
        return np.full(_as_inputs(X).shape[0], self.value)


class White(_Leaf):
    """``k(x_i, x_j) = sigma^2 delta_ij``: independent noise on the observations (eq. 21, 24).

    Only ``k(X)`` (``Y=None``) has it, on its diagonal; ``k(X, Y)`` is zero (scikit-learn's
    ``WhiteKernel`` convention).

    Args:
        noise_level: noise variance ``sigma^2`` (squared units of the outputs), > 0.
        noise_level_bounds: (low, high) for optimization, or "fixed".
    """

    _names = ("noise_level",)

    def __init__(self, noise_level: float = 1.0, noise_level_bounds: Bounds = DEFAULT_BOUNDS) -> None:
        super().__init__(noise_level=(noise_level, noise_level_bounds))

    @property
    def noise_level(self) -> float:
        """Noise variance."""
        return float(self._p["noise_level"][0])

    def _cross(self, X, Y):
        return np.zeros((X.shape[0], Y.shape[0]))

    def _gram(self, X, eval_gradient):
        n = X.shape[0]
        off, diag = np.zeros(n * (n - 1) // 2), np.full(n, self.noise_level)
        if not eval_gradient:
            return Gram(off, diag)
        return Gram(off, diag, off[None], diag[None])

    def diag(self, X: np.ndarray) -> np.ndarray:
        return np.full(_as_inputs(X).shape[0], self.noise_level)


class RBF(_Leaf):
    """Squared exponential ``k = exp(-0.5 sum_d (x_id - x_jd)^2 / l_d^2)`` (eq. 24).

    The chapter writes ``exp(-|x_i - x_j|^2 / Theta_2)``: ``Theta_2 = 2 l^2``. Multiply by a
    :class:`Constant` for the output scale ``Theta_1``.

    Args:
        length_scale: ``l`` (units of the inputs), a scalar (isotropic) or one per input
            dimension, shape (D,) (automatic relevance determination).
        length_scale_bounds: (low, high) for optimization, or "fixed".
    """

    _names = ("length_scale",)

    def __init__(self, length_scale: float | Sequence[float] = 1.0, length_scale_bounds: Bounds = DEFAULT_BOUNDS) -> None:
        super().__init__(length_scale=(length_scale, length_scale_bounds))

    @property
    def length_scale(self) -> float | np.ndarray:
        """Length scale(s)."""
        return self._get("length_scale")

    def _check_dim(self, X: np.ndarray) -> np.ndarray:
        ls = self._p["length_scale"]
        if ls.size > 1 and ls.size != X.shape[1]:
            raise InputError(f"RBF: {ls.size} length scales for {X.shape[1]}-D inputs")
        return ls

    def _cross(self, X, Y):
        ls = self._check_dim(X)
        return np.exp(-0.5 * cdist(X / ls, Y / ls, "sqeuclidean"))

    def _gram(self, X, eval_gradient):
        ls = self._check_dim(X)
        Xs = X / ls
        d2 = pdist(Xs, "sqeuclidean")
        off = np.exp(-0.5 * d2)
        diag = np.ones(X.shape[0])
        if not eval_gradient:
            return Gram(off, diag)
        if ls.size == 1:
            d_off = (off * d2)[None]  # dK/dlog l = K |x_i - x_j|^2 / l^2
        else:  # dK/dlog l_d = K (x_id - x_jd)^2 / l_d^2, one row per input dimension
            d_off = np.stack([pdist(Xs[:, [d]], "sqeuclidean") for d in range(ls.size)]) * off
        return Gram(off, diag, d_off, np.zeros((ls.size, X.shape[0])))

    def diag(self, X: np.ndarray) -> np.ndarray:
        return np.ones(_as_inputs(X).shape[0])


class Periodic(_Leaf):
    """Exp-sine-squared ``k = exp(-2 sin^2(pi |x_i - x_j| / p) / l^2)`` (periodic kernel).

    Args:
        length_scale: ``l`` (dimensionless: it scales ``sin``), > 0.
        period: ``p`` (units of the inputs), > 0.
        length_scale_bounds, period_bounds: (low, high) for optimization, or "fixed".
    """

    _names = ("length_scale", "period")

    def __init__(
        self,
        length_scale: float = 1.0,
        period: float = 1.0,
        length_scale_bounds: Bounds = DEFAULT_BOUNDS,
        period_bounds: Bounds = DEFAULT_BOUNDS,
    ) -> None:
        super().__init__(length_scale=(length_scale, length_scale_bounds), period=(period, period_bounds))
        if self._p["length_scale"].size != 1 or self._p["period"].size != 1:
            raise InputError("Periodic: length_scale and period must be scalars")

    @property
    def length_scale(self) -> float:
        """Length scale ``l``."""
        return self._get("length_scale")  # type: ignore[return-value]

    @property
    def period(self) -> float:
        """Period ``p``."""
        return self._get("period")  # type: ignore[return-value]

    def _cross(self, X, Y):
        s = np.sin(np.pi * cdist(X, Y, "euclidean") / self.period)
        return np.exp(-2.0 * (s / self.length_scale) ** 2)

    def _gram(self, X, eval_gradient):
        ls, p = self.length_scale, self.period
        arg = pdist(X, "euclidean")
        arg *= np.pi / p
        s = np.sin(arg)
        s2 = (s / ls) ** 2
        off = np.exp(-2.0 * s2)
        diag = np.ones(X.shape[0])
        if not eval_gradient:
            return Gram(off, diag)
        d_off = np.empty((2, off.size))
        np.multiply(4.0 * s2, off, out=d_off[0])  # dK/dlog l
        np.multiply(arg * (4.0 / ls**2) * s * np.cos(arg), off, out=d_off[1])  # dK/dlog p
        return Gram(off, diag, d_off, np.zeros((2, X.shape[0])))

    def diag(self, X: np.ndarray) -> np.ndarray:
        return np.ones(_as_inputs(X).shape[0])


class _Binary(Kernel):
    """A kernel combining two kernels ``k1`` and ``k2``."""

    def __init__(self, k1: Kernel, k2: Kernel) -> None:
        if not (isinstance(k1, Kernel) and isinstance(k2, Kernel)):
            raise InputError(f"{type(self).__name__}: both operands must be kernels")
        self.k1, self.k2 = k1, k2

    @property
    def hyperparameters(self) -> list[Hyperparameter]:
        out = []
        for prefix, k in (("k1__", self.k1), ("k2__", self.k2)):
            out += [Hyperparameter(prefix + h.name, h.value, h.bounds) for h in k.hyperparameters]
        return out

    def _with_values(self, values: list[np.ndarray]) -> Kernel:
        n1 = len(self.k1.hyperparameters)
        return type(self)(self.k1._with_values(values[:n1]), self.k2._with_values(values[n1:]))

    def spec(self) -> dict[str, Any]:
        return {"type": type(self).__name__, "k1": self.k1.spec(), "k2": self.k2.spec()}


class Sum(_Binary):
    """``k1 + k2``."""

    def _cross(self, X, Y):
        return self.k1._cross(X, Y) + self.k2._cross(X, Y)

    def _gram(self, X, eval_gradient):
        a, b = self.k1._gram(X, eval_gradient), self.k2._gram(X, eval_gradient)
        if not eval_gradient:
            return Gram(a.off + b.off, a.diag + b.diag)
        return Gram(
            a.off + b.off, a.diag + b.diag, np.concatenate([a.d_off, b.d_off]), np.concatenate([a.d_diag, b.d_diag])
        )

    def diag(self, X: np.ndarray) -> np.ndarray:
        return self.k1.diag(X) + self.k2.diag(X)

    def __repr__(self) -> str:
        return f"{self.k1!r} + {self.k2!r}"


class Product(_Binary):
    """``k1 * k2`` (elementwise on Gram matrices)."""

    def _cross(self, X, Y):
        return self.k1._cross(X, Y) * self.k2._cross(X, Y)

    def _gram(self, X, eval_gradient):
        a, b = self.k1._gram(X, eval_gradient), self.k2._gram(X, eval_gradient)
        off, diag = a.off * b.off, a.diag * b.diag
        if not eval_gradient:
            return Gram(off, diag)
        p1, p2 = a.d_off.shape[0], b.d_off.shape[0]
        d_off = np.empty((p1 + p2, off.size))
        np.multiply(a.d_off, b.off, out=d_off[:p1])  # product rule
        np.multiply(b.d_off, a.off, out=d_off[p1:])
        d_diag = np.concatenate([a.d_diag * b.diag, b.d_diag * a.diag])
        return Gram(off, diag, d_off, d_diag)

    def diag(self, X: np.ndarray) -> np.ndarray:
        return self.k1.diag(X) * self.k2.diag(X)

    def __repr__(self) -> str:
        def wrap(k: Kernel) -> str:
            return f"({k!r})" if isinstance(k, Sum) else repr(k)

        return f"{wrap(self.k1)} * {wrap(self.k2)}"


_LEAVES: dict[str, type[_Leaf]] = {"Constant": Constant, "White": White, "RBF": RBF, "Periodic": Periodic}


def kernel_from_spec(spec: dict[str, Any] | str) -> Kernel:
    """Rebuild a kernel from :meth:`Kernel.spec` (a dict or its JSON string)."""
    if isinstance(spec, str):
        spec = json.loads(spec)
    kind = spec.get("type")
    if kind in ("Sum", "Product"):
        cls = Sum if kind == "Sum" else Product
        return cls(kernel_from_spec(spec["k1"]), kernel_from_spec(spec["k2"]))
    if kind not in _LEAVES:
        raise InputError(f"kernel spec: unknown kernel type {kind!r}; valid: {sorted(_LEAVES) + ['Product', 'Sum']}")
    args = {k: (tuple(v) if isinstance(v, list) and k.endswith("_bounds") else v) for k, v in spec.items() if k != "type"}
    return _LEAVES[kind](**args)
