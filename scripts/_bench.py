"""Shared helpers of the benchmarks: BLAS pinned to one thread, timing, a ratio table.

Import this module first in every ``scripts/bench_<area>.py`` (it sets the thread
variables before numpy is imported).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS"):
    os.environ[_var] = "1"

import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from typing import Any  # noqa: E402


def pin_threads() -> None:
    """Pin BLAS/OpenMP pools that are already loaded to one thread (threadpoolctl)."""
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except ImportError:  # the bench extra installs it; the variables above still apply
        pass


def timeit(fn: Callable[[], Any], repeat: int = 7, number: int = 1, warmup: int = 1) -> float:
    """Median wall time of ``fn`` in seconds over ``repeat`` runs of ``number`` calls."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return statistics.median(times)


def interleaved(
    fa: Callable[[], Any], fb: Callable[[], Any], repeat: int = 7, number: int = 1, clock: Callable[[], float] = time.perf_counter
) -> tuple[float, float]:
    """Median times of ``fa`` and ``fb`` measured alternately (after one warm-up call
    each), so that load changes on a shared machine hit both alike. ``clock`` is wall time
    by default; ``time.process_time`` (this process's CPU time) is steadier when other
    processes compete for the cores."""
    fa(), fb()
    ta, tb = [], []
    for _ in range(repeat):
        for f, acc in ((fa, ta), (fb, tb)):
            t0 = clock()
            for _ in range(number):
                f()
            acc.append((clock() - t0) / number)
    return statistics.median(ta), statistics.median(tb)


def table(rows: list[tuple[str, float, float, str]], title: str) -> None:
    """Print ``case | ours | peer | ratio | note`` with times in ms."""
    print(f"\n{title}")
    print(f"{'case':44s} {'ours [ms]':>11s} {'peer [ms]':>11s} {'ratio':>7s}  note")
    for case, ours, peer, note in rows:
        ratio = ours / peer if peer > 0 else float("nan")
        print(f"{case:44s} {1e3 * ours:11.3f} {1e3 * peer:11.3f} {ratio:7.2f}  {note}")
    sys.stdout.flush()


pin_threads()
