"""Running an optimizer: rollouts in parallel on a ``concurrent.futures`` executor.

The rollouts of one update are independent, so they go to an executor: a process pool by
default, or any ``concurrent.futures.Executor`` the caller passes (a Dask cluster's
``client.get_executor()`` spreads them over machines). A rollout that raises or returns
NaN is dropped from its update and reported; an executor that fails mid-run raises
:class:`RolloutError` with the result so far, and the optimizer keeps the state of its
last completed update, so calling :func:`optimize` again resumes.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._validation import check_count
from ..exceptions import InputError, OcctrlError
from ..progress import Progress
from .optimizer import Optimizer


@dataclass
class OptimizationResult:
    """Learning curve and outcome of :func:`optimize`.

    Attributes:
        rollouts: rollouts used after each update (U,).
        cost_of_mean: cost of the search mean after each update (U,) (not counted as rollouts).
        best_theta, best_cost: best rollout seen.
        mean: final mean.
        failures: ``(update, sample index, message)`` of every dropped rollout.
    """

    rollouts: list[int] = field(default_factory=list)
    cost_of_mean: list[float] = field(default_factory=list)
    best_theta: np.ndarray | None = None
    best_cost: float = np.inf
    mean: np.ndarray | None = None
    failures: list[tuple[int, int, str]] = field(default_factory=list)


class RolloutError(OcctrlError, RuntimeError):
    """The executor failed; ``result`` holds what was done, the optimizer its last state."""

    def __init__(self, message: str, result: OptimizationResult) -> None:
        super().__init__(message)
        self.result = result


def _call(cost: Callable[[np.ndarray], Any], theta: np.ndarray) -> tuple[Any, str | None]:
    try:
        return np.asarray(cost(theta), dtype=float), None
    except Exception as exc:  # a user's rollout failing must not poison the update
        return None, f"{type(exc).__name__}: {exc} ({traceback.extract_tb(exc.__traceback__)[-1].lineno})"


def _total(v: np.ndarray | None) -> float:
    if v is None:
        return np.nan
    s = float(np.sum(v))
    return s if np.isfinite(s) else np.nan


def optimize(
    optimizer: Optimizer,
    cost: Callable[[np.ndarray], Any],
    n_updates: int,
    executor: str | cf.Executor | None = "process",
    vectorized: bool = False,
    evaluate_mean: bool = True,
    max_workers: int | None = None,
    progress: bool = True,
    result: OptimizationResult | None = None,
) -> OptimizationResult:
    """Run ``n_updates`` ask/evaluate/tell cycles.

    Args:
        optimizer: any :class:`Optimizer` (its state advances in place).
        cost: ``cost(theta (P,)) -> float`` or per-step costs (T,); with ``vectorized``,
            ``cost(thetas (N, P)) -> (N,)`` or (N, T), evaluated in this process.
            Must be picklable (a module-level function) for a process pool.
        n_updates: number of updates to run.
        executor: ``"process"`` (a ProcessPoolExecutor made and closed here), ``"serial"``
            or None (in this process), or any ``concurrent.futures.Executor`` (not closed).
        evaluate_mean: also evaluate the mean after each update (the learning curve).
        max_workers: pool size for ``"process"`` (default: number of cores).
        progress: show a progress bar with the cost of the mean and the covariance size.
        result: a previous result to extend (resuming after a :class:`RolloutError`).

    Returns:
        the :class:`OptimizationResult`.
    """
    n_updates = check_count(n_updates, "n_updates", minimum=0)
    result = result or OptimizationResult()
    pool, own = _pool(executor, vectorized, max_workers)
    bar = Progress(range(int(n_updates)), f"{type(optimizer).__name__}", enabled=progress)
    try:
        for _ in bar:
            thetas = optimizer.ask()
            costs = _costs(_evaluate(cost, thetas, vectorized, pool, optimizer, result), optimizer.n_updates, result)
            optimizer.tell(thetas, costs)
            result.rollouts.append(optimizer.n_rollouts)
            if evaluate_mean:
                v = _evaluate(cost, optimizer.mean[None], vectorized, pool, optimizer, result)[0][0]
                result.cost_of_mean.append(_total(v))
                bar.info = f"cost(mean) {result.cost_of_mean[-1]:.4g}  tr(cov) {np.trace(optimizer.cov):.3g}"
    finally:
        if own and pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
        result.best_theta, result.best_cost, result.mean = optimizer.best_theta.copy(), optimizer.best_cost, optimizer.mean.copy()
    return result


def _pool(executor: str | cf.Executor | None, vectorized: bool, max_workers: int | None) -> tuple[cf.Executor | None, bool]:
    """The executor of the rollouts (None: in this process) and whether it is made here (to close)."""
    if vectorized or executor in (None, "serial"):
        return None, False
    if executor == "process":
        return cf.ProcessPoolExecutor(max_workers=max_workers or os.cpu_count()), True
    if isinstance(executor, cf.Executor):
        return executor, False
    raise InputError(f"executor must be 'process', 'serial', None or a concurrent.futures.Executor, got {executor!r}")


def _evaluate(
    cost: Callable[[np.ndarray], Any], thetas: np.ndarray, vectorized: bool, pool: cf.Executor | None, optimizer: Optimizer,
    result: OptimizationResult,
) -> list[tuple[Any, str | None]]:  # fmt: skip
    """``(cost, None)`` or ``(None, error message)`` of every parameter vector (N, P); raises
    :class:`RolloutError` (holding ``result``) when the executor itself fails."""
    if vectorized:
        try:
            vals = np.asarray(cost(thetas), dtype=float)
        except Exception as exc:
            raise InputError(f"vectorized cost failed: {type(exc).__name__}: {exc}") from exc
        return [(v, None) for v in vals]
    if pool is None:
        return [_call(cost, th) for th in thetas]
    try:
        futures = [pool.submit(_call, cost, th) for th in thetas]
        return [f.result() for f in futures]
    except Exception as exc:  # broken pool, lost worker, cancelled cluster
        raise RolloutError(f"executor failed at update {optimizer.n_updates}: {type(exc).__name__}: {exc}", result) from exc


def _costs(outs: list[tuple[Any, str | None]], update: int, result: OptimizationResult) -> np.ndarray:
    """Costs (N,) or step costs (N, T) of one update, NaN for the dropped rollouts (recorded
    in ``result.failures``)."""
    vals = []
    for i, (v, err) in enumerate(outs):
        if err is not None or v is None or not np.all(np.isfinite(v)):
            result.failures.append((update, i, err or "non-finite cost"))
            v = None
        vals.append(v)
    shapes = {np.shape(v) for v in vals if v is not None}
    if len(shapes) > 1:
        raise InputError(f"cost returned values of different shapes {shapes}")
    shape = shapes.pop() if shapes else ()
    costs = np.array([np.full(shape, np.nan) if v is None else v for v in vals])
    if costs.ndim > 2:
        raise InputError(f"cost must return a scalar or a 1-D array of step costs, got shape {shape}")
    return costs
