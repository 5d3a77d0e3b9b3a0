"""Base class of every model: ``.npz`` persistence (no pickle), ``repr``, fitted checks.

A subclass implements three hooks:

- ``_config() -> dict``: its constructor arguments (JSON-serializable),
- ``_state() -> dict[str, np.ndarray]``: its fitted parameters,
- ``_set_state(state)``: restores them,

and calls ``self._mark_fitted()`` at the end of ``fit``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from .._validation import open_npz
from ..exceptions import DataFileError, NotFittedError

M = TypeVar("M", bound="Model")


class Model:
    """Common persistence and bookkeeping of occtrl models."""

    _fitted: bool = False

    # -- hooks
    def _config(self) -> dict[str, Any]:
        raise NotImplementedError

    def _state(self) -> dict[str, np.ndarray]:
        raise NotImplementedError

    def _set_state(self, state: dict[str, np.ndarray]) -> None:
        raise NotImplementedError

    # -- bookkeeping
    def _mark_fitted(self) -> None:
        self._fitted = True

    def _check_fitted(self) -> None:
        if not self._fitted:
            raise NotFittedError(f"{type(self).__name__} is not fitted: call fit() first")

    @property
    def fitted(self) -> bool:
        """True after ``fit`` (or ``load``)."""
        return self._fitted

    def _size(self) -> str:
        """Extra text for ``repr`` (e.g. number of parameters); override when useful."""
        return ""

    def __repr__(self) -> str:
        cfg = ", ".join(f"{k}={v!r}" for k, v in self._config().items())
        size = self._size()
        status = size if self._fitted and size else ("fitted" if self._fitted else "not fitted")
        return f"{type(self).__name__}({cfg}) [{status}]"

    # -- persistence
    #: State entries whose NaN means "unknown" (e.g. a GMM's data range after ``from_params``).
    _nan_state: tuple[str, ...] = ()

    def save(self, path: str | Path) -> None:
        """Write the configuration and fitted parameters to ``.npz`` (no pickle)."""
        self._check_fitted()
        state = {k: np.asarray(v) for k, v in self._state().items()}
        meta = json.dumps({"class": type(self).__name__, "config": self._config()})
        np.savez(path, __meta__=np.array(meta), **state)

    @classmethod
    def load(cls: type[M], path: str | Path) -> M:
        """Read a model written by :meth:`save`.

        Raises:
            DataFileError: a missing, corrupt or foreign file, or one holding another
                model (the message names the file).
        """
        with open_npz(path, f"{cls.__name__} model") as f:
            if "__meta__" not in f.files:
                raise DataFileError(f"{path}: not a saved occtrl model (no __meta__ entry)")
            try:
                meta = json.loads(str(f["__meta__"]))
                name, config = meta["class"], meta["config"]
            except (ValueError, KeyError, TypeError) as exc:
                raise DataFileError(f"{path}: unreadable model metadata ({exc})") from None
            if name != cls.__name__:
                raise DataFileError(f"{path}: holds a {name}, not a {cls.__name__}")
            state = {k: f[k] for k in f.files if k != "__meta__"}
            for k, a in state.items():  # a fitted model holds finite numbers (but its documented unknowns)
                if a.dtype.kind in "fc" and k not in cls._nan_state and not np.isfinite(a).all():
                    raise DataFileError(f"{path}: invalid {cls.__name__} data (non-finite values in {k!r})")
            try:
                model = cls(**config)
                model._set_state(state)
            except (KeyError, TypeError, ValueError, IndexError) as exc:
                raise DataFileError(f"{path}: invalid {cls.__name__} data ({type(exc).__name__}: {exc})") from None
        model._mark_fitted()
        return model
