"""LASA benchmark of the autonomous dynamical systems (reduced by default; ``shapes=all``
for the 26 + 4 shapes): tables of velocity RMSE, cosine error, DTW, swept error area,
convergence and fit time, and Fig. 4-style flow fields with energy level sets."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Annotated, Any

import numpy as np

import occtrl as oc
from occtrl.data import lasa_names, multi_model_names
from occtrl.ds.benchmark import DEFAULT_METHODS, METHODS, format_tables, make_policy, run_benchmark, single_pattern_names
from occtrl.options import Choices, Range
from occtrl.viz.flow import grid_2d, plot_flow_field, plt
from occtrl.viz.plots import save_figure

NAME = "lasa_ds_benchmark"
DESCRIPTION = "LASA benchmark of GMR-DS, SEDS, CLF-DM and the diffeomorphic DS (tables + flow fields)"


def _flow_figure(shape: str, methods: list[str], out: Path) -> None:
    demos = oc.data.lasa(shape)
    train, test = demos[:4], demos[4:7]
    allx = np.vstack([d.x for d in demos])
    gx, gy, pts = grid_2d(allx.min(0), allx.max(0), 60, margin=0.12)
    fig, axs = plt.subplots(1, len(methods), figsize=(4.2 * len(methods), 4.2), squeeze=False)
    for ax, m in zip(axs[0], methods):
        pol = make_policy(m)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            pol.fit(train)
        plot_flow_field(ax, gx, gy, pol.f(pts), pol.energy(pts) if pol.has_energy else None)
        for d in train:
            ax.plot(d.x[:, 0], d.x[:, 1], color="0.6", lw=1.0)
        for d in test:
            ax.plot(d.x[:, 0], d.x[:, 1], color="tab:blue", lw=1.0)
            r = pol.rollout(d.x[0], d.duration / (d.T - 1), 3 * d.T, tol=1.0)
            ax.plot(r.path(0)[:, 0], r.path(0)[:, 1], "r", lw=1.5)
        ax.plot(*pol.attractor, "w*", ms=10)
        ax.set_title(METHODS[m][2])
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(f"LASA {shape}: train (grey), test (blue), reproductions from test starts (red)")
    fig.tight_layout()
    save_figure(fig, out)


def run(
    out_dir: Path,
    shapes: Annotated[str, Choices(lasa_names, what="LASA shape", multiple=True, extra=("all",))] = "Angle,CShape,GShape,Sine,Snake",
    methods: Annotated[str, Choices(METHODS, what="method", multiple=True)] = ",".join(DEFAULT_METHODS),
    workers: Annotated[int, Range(1, 64)] = 2,
    horizon: Annotated[float, Range(0.0, 1000.0, open_lo=True)] = 30.0,
    figure_shapes: Annotated[str, Choices(lasa_names, what="LASA shape", multiple=True, allow_empty=True)] = "Snake,Angle",
    progress: bool = True,
) -> dict[str, Any]:
    """The benchmark over shapes and methods: tables.txt, the per-shape results, flow-field figures.

    Args:
        shapes: comma-separated LASA shapes, or all (the 26 + 4 shapes).
        methods: comma-separated methods.
        workers: worker processes.
        horizon: length of the convergence rollouts, in multiples of a demo's number of samples.
        figure_shapes: comma-separated shapes drawn as flow fields (empty: none).
        progress: show progress on stderr.
    """
    names = single_pattern_names() + multi_model_names() if shapes == "all" else [s for s in shapes.split(",") if s]
    meths = [m for m in methods.split(",") if m]
    results = run_benchmark(names, meths, max_workers=workers, horizon=horizon, progress=progress)
    text = format_tables(results, meths)
    (out_dir / "tables.txt").write_text(text + "\n")
    for s in [s for s in figure_shapes.split(",") if s]:
        _flow_figure(s, meths, out_dir / f"flow_{s}.png")
    single = set(single_pattern_names())
    summary: dict[str, Any] = {}
    for m in meths:
        rs = [r for r in results if r["method"] == m and r["shape"] in single and "error" not in r]
        if rs:
            summary[m] = {k: float(np.mean([r[k] for r in rs])) for k in ("rmse", "cos", "dtw", "sea", "conv", "conv_demo", "fit_s")}
            summary[m]["shapes_all_converged"] = int(sum(r["conv"] == 1.0 and r["conv_demo"] == 1.0 for r in rs))
            summary[m]["n_shapes"] = len(rs)
    return {"shapes": names, "methods": meths, "mean_single_pattern": summary, "results": results}
