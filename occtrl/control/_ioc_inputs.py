"""Checked inputs of the IOC estimators (:mod:`occtrl.control.ioc`): demonstrations, segment labels, targets."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import as_array, check_finite
from ..exceptions import InputError
from ..reference import Reference
from .system import LinearSystem


def check_demos(X: Any, n: int | None = None) -> np.ndarray:
    """Demonstrations as (M, T, n): an array (M, T, n) or (T, n), or a list of (T, n) arrays."""
    if isinstance(X, np.ndarray) and X.ndim == 2:
        X = X[None]
    if isinstance(X, np.ndarray):
        arr = as_array(X, "demos", ndim=3)
    elif isinstance(X, (str, bytes)) or not hasattr(X, "__iter__"):
        raise InputError(f"demos: expected an array (M, T, n) or a list of (T, n) arrays, got {type(X).__name__}")
    else:
        items = [as_array(x, f"demo {j}", ndim=2) for j, x in enumerate(X)]
        if not items:
            raise InputError("demos: no demonstration given")
        shapes = {x.shape for x in items}
        if len(shapes) > 1:
            raise InputError(
                f"demos: all demonstrations need the same shape (T, n); got {sorted(shapes)} (resample them)"
            )
        arr = np.stack(items)
    if arr.shape[0] == 0:
        raise InputError("demos: no demonstration given (M = 0)")
    for j, x in enumerate(arr):
        check_finite(x, f"demo {j}")
    if n is not None and arr.shape[2] != n:
        raise InputError(f"demos: state dimension {arr.shape[2]} does not match the system (n = {n})")
    if arr.shape[1] < 2:
        raise InputError("demos: need at least 2 steps")
    return arr


def check_segments(segments: Any, T: int) -> np.ndarray:
    """Segment labels (T,): integers 0 .. S-1 without gaps, -1 on free steps (default: all 0)."""
    if segments is None:
        return np.zeros(T, dtype=int)
    s = np.asarray(segments)
    if s.shape != (T,) or s.dtype.kind not in "iu":
        raise InputError(f"segments: expected integer labels of shape ({T},), got {s.shape} {s.dtype}")
    s = s.astype(int)
    if (s < -1).any():
        raise InputError("segments: labels must be >= 0, or -1 for free steps")
    used = np.unique(s[s >= 0])
    if used.size == 0:
        raise InputError("segments: every step is free (-1)")
    if used.size != used.max() + 1:
        raise InputError(f"segments: labels must be 0 .. S-1 without gaps, got {used.tolist()}")
    return s


def check_targets(mu: Any, T: int, n: int) -> np.ndarray | None:
    """Targets (T, n) from (T, n), (n,) or a :class:`Reference` (its ``mu``); None stays None."""
    if mu is None:
        return None
    if isinstance(mu, Reference):
        mu = mu.mu
    mu = as_array(mu, "mu")
    if mu.shape == (n,):
        mu = np.broadcast_to(mu, (T, n)).copy()
    if mu.shape != (T, n):
        raise InputError(f"mu: expected ({n},) or ({T}, {n}), got {mu.shape}")
    check_finite(mu, "mu")
    return mu


def prepare(system: LinearSystem, X: Any, mu: Any, segments: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Demos (M, T, n), segment labels (T,) (from ``mu.states`` when ``mu`` is a Reference
    and none are given) and targets (T, n) or None, checked against the system."""
    X = check_demos(X, system.n)
    T, n = X.shape[1:]
    if segments is None and isinstance(mu, Reference) and mu.states is not None:
        segments = mu.states
    return X, check_segments(segments, T), check_targets(mu, T, n)
