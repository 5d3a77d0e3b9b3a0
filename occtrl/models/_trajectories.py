"""Read the demonstrations a movement primitive is fitted on (one place for all of them)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import as_array
from ..data import Demo, Demos
from ..exceptions import InputError


def as_demos(data: Any) -> Demos:
    """Accept ``Demos``, one ``Demo``, a ``(t, x)`` pair, or a list of ``Demo`` / ``(t, x)``
    pairs / bare (T, D) arrays (bare arrays get ``t = linspace(0, 1, T)``: 1 s long).

    Every array is copied by :class:`~occtrl.data.Demo`: the caller's arrays (time stamps
    included) are never modified.
    """
    if isinstance(data, (str, bytes)):
        raise InputError(f"expected demonstrations (Demos, Demo, (t, x) pairs or arrays), got a string {data[:40]!r}")
    if isinstance(data, Demos):
        return data
    if isinstance(data, Demo):
        return Demos([data])
    if isinstance(data, np.ndarray):
        if data.dtype.kind not in "iufb":
            raise InputError(f"demonstrations: expected numbers, got an array of dtype {data.dtype}")
        data = [data] if data.ndim <= 2 else list(data)
    elif _is_pair(data):
        return Demos([data])
    try:
        seq = list(data)
    except TypeError:
        raise InputError(f"expected demonstrations (Demos, Demo, (t, x) pairs or arrays), got {type(data).__name__}") from None
    items: list[Demo | tuple[np.ndarray, np.ndarray]] = []
    for i, d in enumerate(seq):
        if isinstance(d, (Demo, tuple)):
            items.append(d)
            continue
        if isinstance(d, (str, bytes)):
            raise InputError(f"demo {i}: expected an array (T, D) of numbers, got a string {d[:40]!r}")
        x = as_array(d, f"demo {i}")
        if x.ndim not in (1, 2):
            raise InputError(f"demo {i}: expected an array (T, D), got shape {x.shape}")
        items.append(Demo(np.linspace(0.0, 1.0, x.shape[0]), x, index=i))
    return Demos(items)


def _is_pair(data: Any) -> bool:
    """A single ``(t, x)`` pair: t of shape (T,), x of shape (T,) or (T, D)."""
    if not (isinstance(data, tuple) and len(data) == 2) or isinstance(data[0], Demo):
        return False
    try:
        t_shape, x_shape = np.shape(data[0]), np.shape(data[1])
    except ValueError:  # ragged nested lists: not a pair (the Demo will name the problem)
        return False
    return len(t_shape) == 1 and len(x_shape) in (1, 2) and x_shape[0] == t_shape[0]
