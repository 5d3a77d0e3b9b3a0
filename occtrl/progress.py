"""Progress reporting for long work (EM iterations, rollouts, sweeps), on stderr."""

from __future__ import annotations

import sys
import time
from collections.abc import Iterable, Iterator
from typing import TypeVar

T = TypeVar("T")


class Progress:
    """A minimal progress bar: ``for x in Progress(items, "EM"): ...``.

    Prints at most every ``interval`` seconds, and a final line with the elapsed time.
    Silent when ``enabled`` is False.
    """

    def __init__(self, iterable: Iterable[T], label: str, total: int | None = None, enabled: bool = True, interval: float = 0.5) -> None:
        self.iterable = iterable
        self.label = label
        self.total = total if total is not None else (len(iterable) if hasattr(iterable, "__len__") else None)  # type: ignore[arg-type]
        self.enabled = enabled
        self.interval = interval
        self.info = ""

    def __iter__(self) -> Iterator[T]:
        start = last = time.perf_counter()
        i = 0
        for i, item in enumerate(self.iterable, 1):
            yield item
            now = time.perf_counter()
            if self.enabled and now - last >= self.interval:
                last = now
                self._print(i, now - start, end="\r")
        if self.enabled:
            self._print(i, time.perf_counter() - start, end="\n")

    def _print(self, i: int, elapsed: float, end: str) -> None:
        total = f"/{self.total}" if self.total else ""
        info = f"  {self.info}" if self.info else ""
        sys.stderr.write(f"{self.label}: {i}{total}  {elapsed:6.1f} s{info}\x1b[K{end}")
        sys.stderr.flush()


def stage(message: str, enabled: bool = True) -> None:
    """Print one line announcing a stage of a pipeline."""
    if enabled:
        sys.stderr.write(f"[occtrl] {message}\n")
        sys.stderr.flush()
