"""Input checks shared by all modules: one place for 'is this array what we need'."""

from __future__ import annotations

from typing import Any

import numpy as np

from .exceptions import InputError


def as_array(value: Any, name: str, ndim: int | None = None, dtype: type = float) -> np.ndarray:
    """Return ``value`` as a new float array (never a view of the caller's data).

    Args:
        value: anything ``numpy.asarray`` accepts.
        name: how the argument is called in error messages.
        ndim: required number of dimensions, or None for any.
        dtype: element type.

    Raises:
        InputError: on a wrong number of dimensions or non-numeric content.
    """
    try:
        arr = np.array(value, dtype=dtype, copy=True)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name}: cannot be read as a numeric array ({exc})") from None
    if ndim is not None and arr.ndim != ndim:
        raise InputError(f"{name}: expected {ndim}-D array, got shape {arr.shape}")
    return arr


def check_finite(arr: np.ndarray, name: str) -> None:
    """Raise naming the first non-finite sample (row) of ``arr``."""
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = np.argwhere(bad)[0]
        where = f"sample {idx[0]}" if arr.ndim >= 1 else "value"
        if arr.ndim >= 2:
            where += f", dimension {idx[1]}"
        raise InputError(f"{name}: non-finite value ({arr[tuple(idx)]}) at {where}")


def finite_array(value: Any, name: str, ndim: int | None = None) -> np.ndarray:
    """``as_array`` followed by ``check_finite``."""
    arr = as_array(value, name, ndim)
    check_finite(arr, name)
    return arr


def check_dims(dims: Any, n: int, name: str) -> np.ndarray:
    """Validate a list of dimension indices in ``range(n)``, without repeats."""
    idx = np.atleast_1d(np.asarray(dims))
    if idx.dtype.kind not in "iu":
        raise InputError(f"{name}: dimension indices must be integers, got {dims!r}")
    if idx.size == 0:
        raise InputError(f"{name}: empty list of dimensions")
    if (idx < 0).any() or (idx >= n).any():
        raise InputError(f"{name}: indices {idx.tolist()} out of range for {n} dimensions")
    if len(set(idx.tolist())) != idx.size:  # (np.unique is slow on the usual few indices)
        raise InputError(f"{name}: repeated indices {idx.tolist()}")
    return idx.astype(int)


def finite_vector(value: Any, size: int, name: str) -> np.ndarray:
    """A copy of ``value`` as a finite flat vector of ``size`` entries."""
    arr = as_array(value, name).ravel()
    if arr.size != size:
        raise InputError(f"{name}: expected {size} values, got shape {np.shape(value)}")
    check_finite(arr, name)
    return arr
