"""A collection of demonstrations of different lengths and the same dimension."""

from __future__ import annotations

import csv
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import overload

import numpy as np

from .._validation import open_npz
from ..exceptions import DataFileError, InputError
from .demo import Demo


class Demos(Sequence[Demo]):
    """An immutable, list-like sequence of :class:`Demo` with the same dimension D.

    Args:
        demos: the demonstrations (``Demo`` objects, or ``(t, x)`` pairs).
        names: optional column names of the positions (length D).

    Raises:
        InputError: empty collection, or demos of different D (both shapes are named).
    """

    def __init__(self, demos: Iterable[Demo | tuple[np.ndarray, np.ndarray]], names: Sequence[str] | None = None) -> None:
        items: list[Demo] = []
        if isinstance(demos, (str, bytes)) or not hasattr(demos, "__iter__"):
            raise InputError(f"Demos: expected an iterable of Demo or (t, x) pairs, got {type(demos).__name__}")
        for i, d in enumerate(demos):
            if not isinstance(d, Demo):
                try:
                    t, x = d
                except (TypeError, ValueError):
                    raise InputError(f"demo {i}: expected a Demo or a (t, x) pair") from None
                d = Demo(t, x, index=i)
            items.append(d)
        if not items:
            raise InputError("Demos: no demonstration given")
        D = items[0].D
        for i, d in enumerate(items):
            if d.D != D:
                raise InputError(
                    f"Demos: demo {i} has shape {d.x.shape} (D={d.D}) but demo 0 has shape {items[0].x.shape} (D={D})"
                )
        if names is not None:
            names = [str(n) for n in names]
            if len(names) != D:
                raise InputError(f"Demos: {len(names)} names for D={D}")
        self._demos = tuple(items)
        self.names = list(names) if names is not None else [f"x{k}" for k in range(D)]

    # -- sequence protocol
    def __len__(self) -> int:
        return len(self._demos)

    @overload
    def __getitem__(self, index: int) -> Demo: ...
    @overload
    def __getitem__(self, index: slice) -> Demos: ...
    def __getitem__(self, index: int | slice | Sequence[int]) -> Demo | Demos:
        if isinstance(index, slice):
            return Demos(self._demos[index], self.names)
        if isinstance(index, (int, np.integer)):
            return self._demos[index]
        return Demos([self._demos[int(i)] for i in index], self.names)

    def __iter__(self) -> Iterator[Demo]:
        return iter(self._demos)

    def __repr__(self) -> str:
        lengths = sorted({d.T for d in self._demos})
        ln = str(lengths[0]) if len(lengths) == 1 else f"{lengths[0]}..{lengths[-1]}"
        return f"Demos(n={len(self)}, D={self.D}, T={ln})"

    @property
    def D(self) -> int:
        """Dimension of the positions."""
        return self._demos[0].D

    # -- transforms (each returns new data)
    def resample(self, T: int) -> Demos:
        """Time-normalised copy: every demo on ``T`` samples evenly spaced over its own span."""
        return Demos([d.resample(T) for d in self._demos], self.names)

    def features(self, order: int = 1, time: bool = False, given: bool = True) -> list[np.ndarray]:
        """Per demo ``[t?, x, dx, ..., d^order x]``: list of (T_m, D * (order + 1) (+1)) arrays."""
        return [d.features(order, time, given) for d in self._demos]

    def stacked(self, order: int = 0, time: bool = False, given: bool = True) -> np.ndarray:
        """All demos' features concatenated along time, shape (sum T_m, ...)."""
        return np.vstack(self.features(order, time, given))

    # -- persistence
    def save(self, path: str | Path) -> None:
        """Write to ``.npz`` (no pickle)."""
        arrays: dict[str, np.ndarray] = {"names": np.array(self.names), "n": np.array(len(self))}
        for i, d in enumerate(self._demos):
            arrays[f"t_{i}"] = d.t
            arrays[f"x_{i}"] = d.x
            for k, v in d.given_derivatives.items():
                arrays[f"d{k}_{i}"] = v
        np.savez(path, **arrays)

    @classmethod
    def load(cls, path: str | Path) -> Demos:
        """Read demos written by :meth:`save`.

        Raises:
            DataFileError: a missing, corrupt or foreign file (the message names it).
        """
        with open_npz(path, "Demos") as f:
            if "n" not in f.files or "names" not in f.files:
                raise DataFileError(f"{path}: not saved Demos (no 'n' or 'names' entry)")
            n = int(f["n"])
            demos = []
            for i in range(n):
                if f"t_{i}" not in f.files or f"x_{i}" not in f.files:
                    raise DataFileError(f"{path}: demo {i} of {n} is missing (no t_{i} or x_{i} entry)")
                ders = {int(k.split("_")[0][1:]): f[k] for k in f.files if k.startswith("d") and k.endswith(f"_{i}")}
                try:
                    demos.append(Demo(f[f"t_{i}"], f[f"x_{i}"], ders, index=i))
                except InputError as exc:
                    raise DataFileError(f"{path}: {exc}") from None
            return cls(demos, [str(s) for s in f["names"]])

    def to_csv(self, folder: str | Path, time_column: str = "t") -> list[Path]:
        """Write one CSV file per demo (``demo_000.csv`` ...), header ``t, names...``."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        paths = []
        for i, d in enumerate(self._demos):
            p = folder / f"demo_{i:03d}.csv"
            np.savetxt(p, np.column_stack([d.t, d.x]), delimiter=",", header=",".join([time_column, *self.names]), comments="", fmt="%.17g")
            paths.append(p)
        return paths

    @classmethod
    def from_csv(cls, paths: str | Path | Sequence[str | Path], time_column: str = "t") -> Demos:
        """Read demos from CSV files (one per demo, header row with column names).

        Args:
            paths: one file or a list of files.
            time_column: name of the time column; every other column is a position.
        """
        if isinstance(paths, (str, Path)):
            paths = [paths]
        if not isinstance(paths, Sequence) or isinstance(paths, bytes) or not paths:
            raise InputError(f"from_csv: paths: expected a file path or a non-empty list of them, got {paths!r}"[:200])
        demos, names = [], None
        for i, p in enumerate(paths):
            p = Path(p)
            try:
                with p.open(newline="") as fh:
                    header = next(csv.reader(fh))
                data = np.loadtxt(p, delimiter=",", skiprows=1, ndmin=2)
            except (OSError, StopIteration, ValueError) as exc:
                raise DataFileError(f"{p}: cannot read CSV demo ({exc})") from None
            header = [h.strip() for h in header]
            if time_column not in header:
                raise DataFileError(f"{p}: no time column {time_column!r} in header {header}")
            if data.shape[1] != len(header):
                raise DataFileError(f"{p}: {data.shape[1]} columns but {len(header)} names in the header")
            tc = header.index(time_column)
            cols = [c for c in range(len(header)) if c != tc]
            these = [header[c] for c in cols]
            if names is not None and these != names:
                raise InputError(f"{p}: columns {these} differ from the first file's {names}")
            names = these
            demos.append(Demo(data[:, tc], data[:, cols], index=i))
        return cls(demos, names)

    @classmethod
    def from_folder(cls, folder: str | Path, pattern: str = "*.csv", time_column: str = "t") -> Demos:
        """Read every CSV file matching ``pattern`` in ``folder`` (sorted by name)."""
        folder = Path(folder)
        if not folder.is_dir():
            raise DataFileError(f"{folder}: not a folder")
        paths = sorted(folder.glob(pattern))
        if not paths:
            raise DataFileError(f"{folder}: no file matches {pattern!r}")
        return cls.from_csv(paths, time_column)
