"""One demonstration: time stamps and positions, with optional given derivatives."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from .._validation import as_array, check_count, check_finite, check_magnitude
from ..exceptions import InputError


def check_time_stamps(t: Any, n: int | None = None, label: str = "t", min_samples: int = 2) -> np.ndarray:
    """Time stamps (T,) in seconds: finite, strictly increasing, at least ``min_samples``,
    and ``n`` of them when given (the number of samples they stamp). Returns a copy;
    errors start with ``label`` (who owns the stamps)."""
    t = as_array(t, f"{label} t", ndim=1)
    if n is not None and t.shape[0] != n:
        raise InputError(f"{label}: {t.shape[0]} time stamps for {n} samples")
    if t.shape[0] < min_samples:
        raise InputError(f"{label}: needs at least {min_samples} samples, got {t.shape[0]}")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise InputError(f"{label}: non-finite t ({t[bad[0]]}) at sample {bad[0]}")
    check_magnitude(t, f"{label} t")  # durations are squared (accelerations)
    steps = np.diff(t)
    if (steps <= 0).any():
        i = int(np.flatnonzero(steps <= 0)[0])
        raise InputError(f"{label}: time stamps not increasing at sample {i + 1} ({t[i]} -> {t[i + 1]}; they must strictly increase)")
    return t


def finite_difference(t: np.ndarray, y: np.ndarray, order: int = 1) -> np.ndarray:
    """Derivative of order ``order`` of samples ``y`` (T, D) at (possibly non-uniform) ``t`` (T,).

    Each order is a second-order accurate central difference inside and a one-sided
    second-order difference at the borders (``numpy.gradient`` with ``edge_order=2``), so a
    quadratic is differentiated exactly.

    Raises:
        InputError: non-finite values, time stamps that are not strictly increasing (a
            repeated stamp would divide by zero), ``len(t) != len(y)``, fewer than 3
            samples, or an order that is not an integer >= 0.
    """
    order = check_count(order, "finite_difference: order", minimum=0)
    out = as_array(y, "finite_difference: y")
    if out.ndim == 0:
        raise InputError("finite_difference: y must have one row per time stamp, got a scalar")
    t = check_time_stamps(t, out.shape[0], "finite_difference", min_samples=3 if order else 1)
    check_finite(out.reshape(out.shape[0], -1), "finite_difference: y")
    for _ in range(order):
        out = np.gradient(out, t, axis=0, edge_order=2)
    return out


class Demo:
    """A demonstration.

    Args:
        t: time stamps in seconds, strictly increasing, shape (T,).
        x: positions, shape (T, D) (a (T,) array is read as D = 1).
        derivatives: optional given derivatives ``{order: array (T, D)}``, e.g. ``{1: dx, 2: ddx}``;
            orders not given are computed by finite differences.
        index: position of this demo in its collection, used in error messages.

    The arrays are copied; the caller's arrays are never modified.
    """

    __slots__ = ("t", "x", "_given")

    def __init__(
        self,
        t: np.ndarray,
        x: np.ndarray,
        derivatives: Mapping[int, np.ndarray] | None = None,
        index: int | None = None,
    ) -> None:
        label = "demo" if index is None else f"demo {index}"
        x = as_array(x, f"{label} x")
        if x.ndim == 1:
            x = x[:, None]
        if x.ndim != 2:
            raise InputError(f"{label}: x must be (T, D), got shape {x.shape}")
        t = check_time_stamps(t, x.shape[0], label)
        bad = ~np.isfinite(x)
        if bad.any():
            i, j = np.argwhere(bad)[0]
            raise InputError(f"{label}: non-finite x ({x[i, j]}) at sample {i}")
        given: dict[int, np.ndarray] = {}
        for k, d in (derivatives or {}).items():
            if int(k) != k or k < 1:
                raise InputError(f"{label}: derivative orders must be integers >= 1, got {k}")
            d = as_array(d, f"{label} derivative {k}")
            if d.ndim == 1:
                d = d[:, None]
            if d.shape != x.shape:
                raise InputError(f"{label}: derivative {k} has shape {d.shape}, expected {x.shape}")
            bad = ~np.isfinite(d)
            if bad.any():
                raise InputError(f"{label}: non-finite derivative {k} at sample {np.argwhere(bad)[0][0]}")
            d.setflags(write=False)
            given[int(k)] = d
        t.setflags(write=False)
        x.setflags(write=False)
        self.t, self.x, self._given = t, x, given

    @property
    def T(self) -> int:
        """Number of samples."""
        return self.x.shape[0]

    @property
    def D(self) -> int:
        """Dimension of the positions."""
        return self.x.shape[1]

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]`` in seconds."""
        return float(self.t[-1] - self.t[0])

    @property
    def given_derivatives(self) -> dict[int, np.ndarray]:
        """The derivatives passed at construction (read-only arrays)."""
        return dict(self._given)

    def derivative(self, order: int, given: bool = True) -> np.ndarray:
        """Derivative of the positions, shape (T, D).

        Args:
            order: 0 gives the positions.
            given: use a given derivative of that order when there is one.
        """
        if order == 0:
            return self.x.copy()
        if given and order in self._given:
            return self._given[order].copy()
        return finite_difference(self.t, self.x, order)

    def features(self, order: int = 1, time: bool = False, given: bool = True) -> np.ndarray:
        """``[t?, x, dx, ..., d^order x]``, shape (T, D * (order + 1) (+1 with time))."""
        cols = [self.derivative(k, given) for k in range(order + 1)]
        if time:
            cols.insert(0, self.t[:, None])
        return np.hstack(cols)

    def resample(self, T: int, t_new: np.ndarray | None = None) -> Demo:
        """Linear interpolation onto ``T`` samples evenly spaced over ``[t[0], t[-1]]`` (or ``t_new``
        mapped onto the same span, when given in [0, 1])."""
        T = check_count(T, "resample: T", minimum=2)
        s = np.linspace(0.0, 1.0, T) if t_new is None else as_array(t_new, "resample: t_new", ndim=1)
        tq = self.t[0] + s * self.duration
        interp = lambda y: np.column_stack([np.interp(tq, self.t, y[:, d]) for d in range(y.shape[1])])  # noqa: E731
        return Demo(tq, interp(self.x), {k: interp(v) for k, v in self._given.items()})

    def __repr__(self) -> str:
        extra = f", given={sorted(self._given)}" if self._given else ""
        return f"Demo(T={self.T}, D={self.D}, duration={self.duration:.3g} s{extra})"
