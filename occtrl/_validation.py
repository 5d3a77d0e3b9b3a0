"""Input checks shared by all modules: one place for 'is this array what we need'."""

from __future__ import annotations

import contextlib
import os
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from .exceptions import DataFileError, InputError, OcctrlError


def as_array(value: Any, name: str, ndim: int | None = None, dtype: type = float) -> np.ndarray:
    """Return ``value`` as a new float array (never a view of the caller's data).

    Args:
        value: anything ``numpy.asarray`` accepts.
        name: how the argument is called in error messages.
        ndim: required number of dimensions, or None for any.
        dtype: element type.

    Raises:
        InputError: on a wrong number of dimensions, non-numeric or complex content.
    """
    if getattr(value, "dtype", None) is not None and np.dtype(value.dtype).kind == "c" and np.dtype(dtype).kind != "c":
        raise InputError(f"{name}: complex values (the imaginary part would be dropped), expected real numbers")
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


#: Largest count (a size, a number of steps or iterations) any setting accepts: arrays of
#: more entries would not fit in memory and loops over them would not end.
MAX_COUNT = 10**8


def check_count(value: Any, name: str, minimum: int = 1, maximum: float = MAX_COUNT) -> int:
    """An integer setting (a number of components, iterations, basis functions ...).

    Accepts Python and numpy integers and integral floats (``3.0``); rejects booleans,
    ``None``, strings, non-integral and non-finite numbers, and values outside
    ``[minimum, maximum]`` (at most :data:`MAX_COUNT`), naming the setting. Never
    truncates: ``2.5`` is an error, not 2.
    """
    hi = min(maximum, MAX_COUNT)
    span = f">= {minimum}" if hi == MAX_COUNT else f"in [{minimum}, {int(hi)}]"
    message = f"{name} must be an integer {span}, got {value!r}"[:300]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputError(message)
    if isinstance(value, (float, np.floating)) and (not np.isfinite(value) or int(value) != value):
        raise InputError(message)
    if value < minimum:
        raise InputError(message)
    if value > hi:
        raise InputError(message if hi != MAX_COUNT else f"{name} must be an integer in [{minimum}, {MAX_COUNT:.0e}], got {value!r}")
    return int(value)


def check_real(value: Any, name: str, minimum: float = 0.0, strict: bool = False, unit: str = "",
               maximum: float = np.inf) -> float:
    """A finite real setting ``>= minimum`` (``> minimum`` when ``strict``) and
    ``<= maximum``; ``unit`` is named in the message (e.g. "squared data units")."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputError(f"{name} must be a finite number, got {value!r}"[:300])
    ok = np.isfinite(float(value)) and (value > minimum if strict else value >= minimum) and value <= maximum
    if not ok:
        rel = ">" if strict else ">="
        top = f" and <= {maximum:g}" if np.isfinite(maximum) else ""
        raise InputError(f"{name} must be finite and {rel} {minimum:g}{top}{f' ({unit})' if unit else ''}, got {value!r}")
    return float(value)


def check_states(states: Any, n_states: int, name: str = "states", T: Any = None) -> np.ndarray:
    """A state sequence: a 1-D array of integers in ``range(n_states)`` with at least one
    step (a copy), of ``T`` steps when ``T`` is given. Integral floats are accepted; NaN,
    fractions, booleans and out-of-range indices are named in the error."""
    s = np.array(states, copy=True)
    if s.ndim != 1 or s.size == 0:
        raise InputError(f"{name}: expected a non-empty 1-D sequence of state indices, got shape {s.shape}")
    if s.dtype.kind == "f" and np.isfinite(s).all() and (s == np.round(s)).all():
        s = s.astype(int)
    if s.dtype.kind not in "iu":
        raise InputError(f"{name}: state indices must be integers, got {states!r}"[:200])
    bad = np.flatnonzero((s < 0) | (s >= n_states))
    if bad.size:
        raise InputError(f"{name}: step {bad[0]} has state {s[bad[0]]}, outside [0, {n_states})")
    if T is not None and check_count(T, "T") != s.size:
        raise InputError(f"reference: T={T} but {s.size} states given")
    return s.astype(int)


#: Data spreads (largest deviation from the mean, data units) outside this range are
#: rejected where covariances (their squares) are formed: they would leave float64.
SPREAD_RANGE = (1e-150, 1e150)


def check_spread(X: np.ndarray, name: str) -> float:
    """Largest deviation ``max |x - mean|`` of samples (N, ...) from their mean; raise when
    it is non-zero and outside :data:`SPREAD_RANGE` (squares would over- or underflow)."""
    spread = float(np.abs(X - X.mean(axis=0)).max(initial=0.0))
    lo, hi = SPREAD_RANGE
    if spread != 0.0 and not lo <= spread <= hi:
        raise InputError(
            f"{name}: the data spread over {spread:.3g} (largest deviation from their mean, data units); "
            f"covariances are squares of it and leave the float64 range outside [{lo:g}, {hi:g}]: rescale the data"
        )
    return spread


def check_magnitude(arr: np.ndarray, name: str) -> None:
    """Raise when an entry of ``arr`` exceeds :data:`SPREAD_RANGE`'s upper end in magnitude:
    its square (a distance, a variance, a log-likelihood) would overflow float64."""
    hi = SPREAD_RANGE[1]
    big = np.abs(arr) > hi
    if big.any():
        idx = tuple(int(i) for i in np.argwhere(big)[0])
        raise InputError(
            f"{name}: value {arr[idx]:.3g} at index {list(idx)} exceeds {hi:g} in magnitude; its square leaves "
            "the float64 range: rescale the data"
        )


@contextlib.contextmanager
def open_npz(path: str | Path, what: str) -> Iterator[Any]:
    """``numpy.load`` of an ``.npz`` archive (no pickle) whose failures name the file: a
    missing, corrupt or non-archive file, or a missing key read inside the block, raise
    :class:`~occtrl.exceptions.DataFileError` with ``path`` and ``what`` it should hold;
    a ``path`` that is not a path (nor an open file) raises :class:`InputError`."""
    if not isinstance(path, (str, bytes, os.PathLike)) and not hasattr(path, "read"):
        raise InputError(f"path: expected a file path (str or os.PathLike) of a saved {what}, got {type(path).__name__} {path!r}"[:200])
    try:
        f = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise DataFileError(f"{path}: no such file (expected a saved {what})") from None
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise DataFileError(f"{path}: cannot read a saved {what} ({type(exc).__name__}: {exc})") from None
    if not isinstance(f, np.lib.npyio.NpzFile):
        raise DataFileError(f"{path}: not an .npz archive (expected a saved {what})")
    try:
        with f:
            yield f
    except OcctrlError:
        raise
    except KeyError as exc:
        raise DataFileError(f"{path}: not a saved {what} (missing {exc})") from None
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as exc:
        raise DataFileError(f"{path}: corrupt {what} archive ({type(exc).__name__}: {exc})") from None
