"""Reading data given as one array, one array with ``lengths``, or a list of sequences.

GMM, HMM, HSMM and the k-bins initialization all accept demonstrations either stacked
(``X (N, D)`` with ``lengths`` summing to N, as hmmlearn does) or as a list of per-demo
arrays ``[(T_0, D), (T_1, D), ...]``. This module turns any of these into a validated list
of new float arrays, naming the offending sequence on bad input.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .._validation import as_array
from ..exceptions import InputError


def as_sequences(
    X: Any,
    lengths: Sequence[int] | np.ndarray | None = None,
    name: str = "X",
    min_length: int = 1,
) -> list[np.ndarray]:
    """Validated list of sequences (copies; the caller's arrays are never modified).

    Args:
        X: an array (N, D) (a (N,) array is read as D = 1), or a list of (T_m, D) arrays
            (or a :class:`~occtrl.data.Demos`, whose positions ``x`` are used).
        lengths: with an array ``X``, the lengths T_m of the consecutive sequences
            (summing to N); None means one sequence.
        name: how ``X`` is called in error messages.
        min_length: minimum number of samples per sequence.

    Returns:
        list of float arrays of shape (T_m, D), all with the same D.

    Raises:
        InputError: wrong shape, lengths that do not add up, a sequence shorter than
            ``min_length``, different D between sequences, or a non-finite value (the
            message names the sequence, the sample and the dimension).
    """
    if hasattr(X, "stacked") and hasattr(X, "features"):  # a Demos collection
        X = [d.x for d in X]
    if isinstance(X, (list, tuple)):
        if lengths is not None:
            raise InputError(f"{name}: give either a list of sequences or lengths, not both")
        if len(X) == 0:
            raise InputError(f"{name}: no sequence given")
        seqs = [as_array(x, f"{name} sequence {m}") for m, x in enumerate(X)]
    else:
        arr = as_array(X, name)
        if arr.ndim == 1:
            arr = arr[:, None]
        if arr.ndim != 2:
            raise InputError(f"{name}: expected shape (N, D), got {arr.shape}")
        if lengths is None:
            seqs = [arr]
        else:
            try:
                ln = np.asarray(lengths)
            except ValueError:  # ragged nested lists
                raise InputError(f"{name}: lengths must be a non-empty list of non-negative integers, got {lengths!r}"[:200]) from None
            if ln.ndim != 1 or ln.size == 0 or ln.dtype.kind not in "iu" or (ln < 0).any():
                raise InputError(f"{name}: lengths must be a non-empty list of non-negative integers, got {lengths!r}")
            if int(ln.sum()) != arr.shape[0]:
                raise InputError(f"{name}: lengths sum to {int(ln.sum())} but X has {arr.shape[0]} samples")
            seqs = np.split(arr, np.cumsum(ln)[:-1])
    out = []
    D = None
    for m, s in enumerate(seqs):
        if s.ndim == 1:
            s = s[:, None]
        if s.ndim != 2:
            raise InputError(f"{name} sequence {m}: expected shape (T, D), got {s.shape}")
        if D is None:
            D = s.shape[1]
        elif s.shape[1] != D:
            raise InputError(f"{name} sequence {m}: has D={s.shape[1]} but sequence 0 has D={D}")
        if s.shape[0] < min_length:
            raise InputError(f"{name} sequence {m}: has {s.shape[0]} samples, needs at least {min_length}")
        bad = ~np.isfinite(s)
        if bad.any():
            t, d = np.argwhere(bad)[0]
            raise InputError(f"{name} sequence {m}: non-finite value ({s[t, d]}) at sample {t}, dimension {d}")
        out.append(s)
    return out
