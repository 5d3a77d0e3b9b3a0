"""The variants of each kind of argument of the input catalogue (``scripts/_catalogue_cases.py``):
NaN/inf entries, empty, ragged and mis-shaped arrays, strings, scales 1e-160..1e160,
identical points, one sample, zero/negative/fractional/huge sizes, crossed and infinite
bounds, indefinite and asymmetric covariances, missing/corrupt/foreign files, ... Each is a
function of the valid value it replaces."""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import numpy as np
from _catalogue_data import _curve, _reference, _sibling, _t, _write

import occtrl as oc


def _nan_at(v: Any, value: float) -> np.ndarray:
    a = np.array(v, dtype=float, copy=True)
    if a.size == 0:
        return a
    a.flat[a.size // 2] = value
    return a


def _scaled(s: float) -> Callable[[Any], Any]:
    return lambda v: np.asarray(v, dtype=float) * s


def _identical(v: Any) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    return np.repeat(a[:1], a.shape[0], axis=0) if a.ndim else a


def _seq_map(f: Callable[[Any], Any]) -> Callable[[Any], Any]:
    """Apply an array variant to every sequence of a list (the x of (t, x) pairs)."""
    def g(v: Any) -> Any:
        return [(p[0], f(p[1])) if isinstance(p, tuple) else f(p) for p in v]
    return g


_COMMON: dict[str, Callable[[Any], Any]] = {
    "none": lambda v: None,
    "string": lambda v: "abc",
    "dict": lambda v: {"a": 1},
}
_ARRAY: dict[str, Callable[[Any], Any]] = {
    "nan": lambda v: _nan_at(v, np.nan),
    "inf": lambda v: _nan_at(v, np.inf),
    "-inf": lambda v: _nan_at(v, -np.inf),
    "empty": lambda v: np.empty((0,) + np.shape(v)[1:]),
    "empty_list": lambda v: [],
    "scalar": lambda v: 1.0,
    "ravel": lambda v: np.ravel(v),
    "extra_dim": lambda v: np.asarray(v)[..., None],
    "transposed": lambda v: np.asarray(v).T,
    "string_entries": lambda v: np.asarray(v).astype(str),
    "complex": lambda v: np.asarray(v) + 1j,
    "list": lambda v: np.asarray(v).tolist(),
    "int": lambda v: np.round(np.asarray(v) * 10).astype(int),
    "bool": lambda v: np.asarray(v) > 0,
    "ragged": lambda v: [[1.0, 2.0], [3.0]],
    "zeros": lambda v: np.zeros_like(np.asarray(v, dtype=float)),
    "negative": lambda v: -np.asarray(v, dtype=float),
    "huge_shape": lambda v: np.zeros((3,) * 7),
    **{f"scale_{s:g}": _scaled(s) for s in (1e-160, 1e-12, 1e12, 1e160)},
}
_DATA: dict[str, Callable[[Any], Any]] = {
    "identical": _identical,
    "one_sample": lambda v: np.asarray(v)[:1],
    "two_samples": lambda v: np.asarray(v)[:2],
    "constant_column": lambda v: np.column_stack([np.asarray(v)[:, :-1], np.ones(len(v))]) if np.ndim(v) == 2 else v,
    "duplicated": lambda v: np.repeat(np.asarray(v), 2, axis=0),
    **{f"identical_x{s:g}": (lambda s: lambda v: _identical(v) * s)(s) for s in (1e-12, 1e12, 1e160)},
    **{f"offset_{s:g}": (lambda s: lambda v: np.asarray(v) + s)(s) for s in (1e6, 1e12)},
}
_COUNT: dict[str, Callable[[Any], Any]] = {
    "zero": lambda v: 0, "negative": lambda v: -1, "fractional": lambda v: 2.5, "integral_float": lambda v: 2.0,
    "inf": lambda v: float("inf"), "nan": lambda v: float("nan"), "huge": lambda v: 10**9, "bool": lambda v: True,
    "numpy_int": lambda v: np.int64(3), "string_number": lambda v: "3", "big_int": lambda v: 10**30, "one": lambda v: 1,
}
_REAL: dict[str, Callable[[Any], Any]] = {
    "zero": lambda v: 0.0, "negative": lambda v: -1.0, "nan": lambda v: float("nan"), "inf": lambda v: float("inf"),
    "-inf": lambda v: float("-inf"), "tiny": lambda v: 1e-300, "huge": lambda v: 1e300, "complex": lambda v: 1 + 1j,
    "array": lambda v: np.array([1.0, 2.0]), "bool": lambda v: True, "int": lambda v: 2, "string_number": lambda v: "1.0",
}
_CHOICE: dict[str, Callable[[Any], Any]] = {
    "unknown": lambda v: "bogus", "empty_string": lambda v: "", "number": lambda v: 3, "upper": lambda v: str(v).upper(),
}
_BOUND: dict[str, Callable[[Any], Any]] = {
    "plus_inf": lambda v: np.inf, "minus_inf": lambda v: -np.inf, "nan": lambda v: np.nan, "crossed": lambda v: 6.0 if v is None or v < 0 else -6.0,
    "wrong_size": lambda v: np.ones(7), "zero": lambda v: 0.0, "huge": lambda v: 1e300,
}
def _square(v: Any) -> np.ndarray:
    """A covariance-like argument as matrices (a scalar as 1 x 1)."""
    a = np.asarray(v, dtype=float)
    return a.reshape(1, 1) if a.ndim < 2 else a


_COV: dict[str, Callable[[Any], Any]] = {
    "indefinite": lambda v: _square(v) - 2 * np.abs(_square(v)).max() * np.eye(_square(v).shape[-1]),
    "asymmetric": lambda v: _square(v) + np.triu(np.ones(_square(v).shape[-2:]), 1) + (np.ndim(v) < 2),
    "singular": lambda v: np.asarray(v, dtype=float) * np.eye(np.shape(v)[-1])[0] if np.ndim(v) >= 2 else 0.0 * np.asarray(v),
    "nan": lambda v: _nan_at(v, np.nan), "inf": lambda v: _nan_at(v, np.inf), "zeros": lambda v: np.zeros_like(np.asarray(v, float)),
    "wrong_size": lambda v: np.eye(np.shape(v)[-1] + 1) if np.ndim(v) >= 2 else np.eye(3), "scale_1e-160": _scaled(1e-160),
    "scale_1e160": _scaled(1e160), "vector": lambda v: np.ones(np.shape(v)[-1]) if np.ndim(v) else np.ones(2),
    "scalar": lambda v: 1.0, "empty": lambda v: np.empty((0, 0)),
}
_DIMS: dict[str, Callable[[Any], Any]] = {
    "out_of_range": lambda v: [7], "negative": lambda v: [-1], "repeated": lambda v: [0, 0], "empty": lambda v: [],
    "float": lambda v: [0.5], "all": lambda v: [0, 1, 2], "nan": lambda v: [np.nan],
}
_STATES: dict[str, Callable[[Any], Any]] = {
    "out_of_range": lambda v: np.full(len(v), 9), "negative": lambda v: -np.ones(len(v), int), "nan": lambda v: _nan_at(v, np.nan),
    "fractional": lambda v: np.asarray(v) + 0.5, "empty": lambda v: np.array([], int), "one": lambda v: np.asarray(v)[:1],
    "2d": lambda v: np.asarray(v)[:, None], "strings": lambda v: ["a"] * len(v), "long": lambda v: np.repeat(v, 50),
}
_INDEX: dict[str, Callable[[Any], Any]] = {
    "past_end": lambda v: 100, "negative": lambda v: -1, "negative_past": lambda v: -100, "float": lambda v: 1.5,
    "slice": lambda v: slice(2, 5), "empty_slice": lambda v: slice(5, 2), "array": lambda v: np.array([0, 2]),
}

_PATH: dict[str, Callable[[Any], Any]] = {
    "missing": lambda v: _sibling(v, ".npz"),
    "folder": lambda v: os.path.dirname(v),
    "empty_file": lambda v: _write(v, b""),
    "text_file": lambda v: _write(v, b"mu,Q\n1,2\n"),
    "random_bytes": lambda v: _write(v, np.random.default_rng(0).bytes(512)),
    "truncated": lambda v: _write(v, open(v, "rb").read()[: os.path.getsize(v) // 2]),
    "zip_header_only": lambda v: _write(v, open(v, "rb").read()[:30]),
    "other_keys": lambda v: (np.savez(v, a=np.ones(3)), v)[1],
    "other_type": lambda v: (oc.data.Demos([(_t(), _curve(0))]).save(v) if "demos" not in v else _reference().save(v), v)[1],
    "nan_content": lambda v: (np.savez(v, **{k: np.full_like(a, np.nan) if a.dtype.kind == "f" else a
                                             for k, a in dict(np.load(v)).items()}), v)[1],
    "object_array": lambda v: (np.savez(v, mu=np.array([{"a": 1}], dtype=object)), v)[1],
    "number": lambda v: 3,
    "bytes_path": lambda v: os.fsencode(v),
}
_CSV: dict[str, Callable[[Any], Any]] = {
    "missing": lambda v: _sibling(v, ".csv"),
    "empty_file": lambda v: _write(v, b""),
    "header_only": lambda v: _write(v, b"t,x,y\n"),
    "no_time_column": lambda v: _write(v, b"a,x,y\n0,1,2\n1,2,3\n"),
    "text_cell": lambda v: _write(v, b"t,x,y\n0,1,2\n1,abc,3\n"),
    "ragged_rows": lambda v: _write(v, b"t,x,y\n0,1,2\n1,2\n"),
    "nan_cell": lambda v: _write(v, b"t,x,y\n0,1,2\n1,nan,3\n2,1,1\n"),
    "repeated_time": lambda v: _write(v, b"t,x,y\n0,1,2\n0,2,3\n"),
    "one_row": lambda v: _write(v, b"t,x,y\n0,1,2\n"),
    "binary": lambda v: _write(v, np.random.default_rng(0).bytes(256)),
    "list_with_missing": lambda v: [v, _sibling(v, ".csv")],
    "empty_list": lambda v: [],
    "number": lambda v: 3,
}

VARIANTS: dict[str, dict[str, Callable[[Any], Any]]] = {
    "data": {**_COMMON, **_ARRAY, **_DATA},
    "array": {**_COMMON, **_ARRAY},
    "vector": {**_COMMON, **_ARRAY},
    "square": {**_COMMON, **_ARRAY, **_COV},
    "time": {**_COMMON, **_ARRAY, "reversed": lambda v: np.asarray(v)[::-1], "repeated": lambda v: np.repeat(np.asarray(v)[:20], 2),
             "short": lambda v: np.asarray(v)[:-3]},
    "seqs": {**_COMMON, "nan": _seq_map(lambda v: _nan_at(v, np.nan)), "inf": _seq_map(lambda v: _nan_at(v, np.inf)),
             "empty_list": lambda v: [], "empty_seq": lambda v: [np.empty((0, 2))] + list(v[1:]), "one_sample": _seq_map(lambda v: np.asarray(v)[:1]),
             "identical": _seq_map(_identical), "mixed_dims": lambda v: [v[0], np.ones((10, 5))], "ragged": lambda v: [[1.0, 2.0], [3.0]],
             "strings": lambda v: ["abc", "def"], "bare_array": lambda v: np.asarray(v[0]), "3d": lambda v: np.ones((2, 3, 4, 5)),
             **{f"scale_{s:g}": _seq_map(_scaled(s)) for s in (1e-160, 1e-12, 1e12, 1e160)},
             **{f"identical_x{s:g}": _seq_map(lambda v, s=s: _identical(v) * s) for s in (1e-12, 1e160)}},
    "count": {**_COMMON, **_COUNT},
    "real": {**_COMMON, **_REAL},
    "choice": {**_COMMON, **_CHOICE},
    "bound": {**_COMMON, **_BOUND},
    "cov": {**_COMMON, **_COV},
    "dims": {**_COMMON, **_DIMS},
    "index": {**_COMMON, **_INDEX},
    "states": {**_COMMON, **_STATES},
    "path": {"none": lambda v: None, "dict": lambda v: {"a": 1}, **_PATH},
    "csv": {"none": lambda v: None, **_CSV},
}
VARIANTS["dsdemos"] = {k: v for k, v in VARIANTS["seqs"].items() if k not in ("bare_array",)}
VARIANTS["dsdemos"]["stationary"] = _seq_map(lambda v: np.zeros_like(np.asarray(v)))
VARIANTS["dsdemos"]["one_demo"] = lambda v: v[:1]
