"""Reward-weighted optimization of DMP weights on the dmpbbo via-point task (section 4.2)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import numpy as np

from occtrl.options import Range
from occtrl.refine import ViapointTask
from occtrl.refine.benchmark import learning_curves, rollouts_to_reach
from occtrl.viz.plots import plt, save_figure

NAME = "viapoint_rl"
DESCRIPTION = "CEM, PoWER, PI-BB, PI2-CMA, CMA-ES, mixture search on the dmpbbo via-point task (learning curves)"
THRESHOLD = 1.1 * 0.0522


def plot_curves(curves: dict[str, dict[str, Any]], path: Path, title: str, threshold: float | None = None) -> None:
    """Median and quartiles of the cost of the mean against rollouts, one line per method."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name, c in curves.items():
        r = c["rollouts"]
        q25, med, q75 = np.percentile(c["costs"], [25, 50, 75], axis=0)
        ax.plot(r, med, label=name, lw=1.5)
        ax.fill_between(r, q25, q75, alpha=0.15)
    if threshold is not None:
        ax.axhline(threshold, color="k", ls="--", lw=0.8, label="1.1 x 0.0522")
    ax.set_yscale("log")
    ax.set_xlabel("rollouts")
    ax.set_ylabel("cost of the search mean [-]")
    ax.set_title(f"{title}: median and quartiles over seeds")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, which="both")
    save_figure(fig, path)


def run(
    out_dir: Path,
    seeds: Annotated[int, Range(1, 100)] = 10,
    updates: Annotated[int, Range(1, 1000)] = 50,
) -> dict[str, Any]:
    """Learning curves of the policy-search methods on the via-point task, over seeds.

    Args:
        seeds: random seeds per method.
        updates: policy updates per run.
    """
    task = ViapointTask(1)
    _, jstar = task.optimum()
    metrics: dict[str, Any] = {"J_star": jstar}
    for n_dims in (1, 2):
        curves = learning_curves(n_dims, seeds=seeds, n_updates=updates)
        plot_curves(curves, out_dir / f"learning_curves_{n_dims}d.png", f"{n_dims}-D via-point task", THRESHOLD if n_dims == 1 else None)
        for name, c in curves.items():
            key = f"{n_dims}d/{name}"
            metrics[f"{key}/final_median"] = float(np.median(c["costs"][:, -1]))
            metrics[f"{key}/rollouts_to_threshold"] = rollouts_to_reach(c["rollouts"], c["costs"], THRESHOLD)
        best = min(curves, key=lambda n: np.median(curves[n]["costs"][:, -1]))
        metrics[f"{n_dims}d/best_method"] = best
        np.savez(out_dir / f"curves_{n_dims}d.npz", **{n.replace(" ", "_"): c["costs"] for n, c in curves.items()})
    return metrics
