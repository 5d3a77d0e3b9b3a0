"""Learning curves of every optimizer on a task, over seeds, on an executor."""

from __future__ import annotations

import concurrent.futures as cf
from collections.abc import Callable
from typing import Any

import numpy as np

from ..progress import Progress
from .cem import CEM
from .cmaes import CMAES
from .covariance_update import CovarianceUpdate
from .mixture_search import MixtureSearch
from .optimizer import Optimizer
from .pi2 import PI2
from .pibb import PIBB
from .power import PoWER
from .runner import optimize
from .viapoint_task import ViapointTask


def default_methods(task: ViapointTask) -> dict[str, Callable[[np.ndarray, np.ndarray, int], Optimizer]]:
    """The optimizers compared on the via-point task, each from (mean, cov, seed).

    Settings: 10 rollouts per update; PI^BB eliteness h = 10; covariance adaptation with
    learning rate 0.2 and a floor of 1 (parameter units squared) unless said otherwise.
    """
    adapt = CovarianceUpdate("adapt", learning_rate=0.2, floor=1.0)
    act = task.psi * task.gating[:, None]
    return {
        "CMA-ES (pycma)": lambda m, c, s: CMAES(m, c, n_samples=10, random_state=s),
        "PI-BB, covariance adaptation": lambda m, c, s: PIBB(m, c, eliteness=10, n_samples=10, covariance=adapt, random_state=s),
        "PI-BB, decay 0.9": lambda m, c, s: PIBB(m, c, eliteness=10, n_samples=10, covariance=CovarianceUpdate("decay", decay=0.9, floor=1.0), random_state=s),
        "PI2-CMA": lambda m, c, s: PI2(m, c, eliteness=10, n_samples=10, activations=np.tile(act, (1, task.n_dims)), covariance=adapt, random_state=s),
        "PoWER": lambda m, c, s: PoWER(m, c, eliteness=10, n_best=10, n_samples=10, covariance=adapt, random_state=s),
        "CEM": lambda m, c, s: CEM(m, c, n_elite=5, n_samples=10, covariance=CovarianceUpdate("adapt", learning_rate=1.0, floor=1.0), random_state=s),
        "Mixture PI-BB": lambda m, c, s: MixtureSearch(m, c, eliteness=10, n_samples=10, covariance=adapt, random_state=s),
    }


def _one(args: tuple[int, str, int, int, str]) -> tuple[str, int, list[int], list[float]]:
    n_dims, name, seed, n_updates, gating = args
    task = ViapointTask(n_dims, gating=gating)  # type: ignore[arg-type]
    make = default_methods(task)[name]
    opt = make(np.zeros(task.n_params), 1000.0 * np.eye(task.n_params), seed)
    cost = task.step_costs if opt.needs_step_costs else task.cost
    res = optimize(opt, cost, n_updates, vectorized=True, progress=False)
    return name, seed, res.rollouts, res.cost_of_mean


def learning_curves(
    n_dims: int = 1,
    methods: list[str] | None = None,
    seeds: int = 10,
    n_updates: int = 50,
    executor: cf.Executor | None = None,
    progress: bool = True,
    gating: str = "current",
) -> dict[str, dict[str, Any]]:
    """Cost of the mean against rollouts for each method and seed.

    Args:
        n_dims, gating: the :class:`ViapointTask` (1-D or 2-D; dmpbbo's current gating or "2018").
        methods: names from :func:`default_methods` (default: all).
        seeds, n_updates: runs per method and updates per run (10 rollouts each).
        executor: a ``concurrent.futures.Executor`` (default: a process pool).
        progress: print progress lines.

    Returns:
        ``{method: {"rollouts": (U,), "costs": (seeds, U)}}``.
    """
    names = methods or list(default_methods(ViapointTask(n_dims)))
    jobs = [(n_dims, n, s, n_updates, gating) for n in names for s in range(seeds)]
    own = executor is None
    pool = cf.ProcessPoolExecutor() if own else executor
    out: dict[str, dict[str, Any]] = {n: {"rollouts": None, "costs": np.empty((seeds, n_updates))} for n in names}
    try:
        futures = [pool.submit(_one, j) for j in jobs]
        for f in Progress(cf.as_completed(futures), f"via-point {n_dims}-D runs", total=len(futures), enabled=progress):
            name, seed, rollouts, costs = f.result()
            out[name]["rollouts"] = np.array(rollouts)
            out[name]["costs"][seed] = costs
    finally:
        if own:
            pool.shutdown()
    return out


def rollouts_to_reach(rollouts: np.ndarray, costs: np.ndarray, threshold: float) -> int | None:
    """First rollout count at which the median (over seeds) cost of the mean is <= threshold."""
    med = np.median(costs, axis=0)
    hit = np.flatnonzero(med <= threshold)
    return int(rollouts[hit[0]]) if hit.size else None
