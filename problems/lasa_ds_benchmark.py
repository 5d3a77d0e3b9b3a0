"""LASA benchmark of the autonomous dynamical systems (reduced by default; ``shapes=all``
for the 26 + 4 shapes): tables of velocity RMSE, cosine error, DTW (ours and ds-opt's
published protocol), swept error area, settling and fit time, a summary per method, and
Fig. 4-style flow fields with energy level sets."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Annotated, Any

import numpy as np

import occtrl as oc
from occtrl.data import lasa_names, multi_model_names
from occtrl.ds.benchmark import DEFAULT_METHODS, EULER, METHODS, format_tables, make_policy, run_benchmark, single_pattern_names
from occtrl.options import Choices, Range
from occtrl.progress import stage
from occtrl.viz.flow import grid_2d, plot_flow_field, plt
from occtrl.viz.plots import save_figure

NAME = "lasa_ds_benchmark"
DESCRIPTION = "LASA benchmark of GMR-DS, SEDS, CLF-DM and the diffeomorphic DS (tables + flow fields)"
SUMMARY_KEYS = ("rmse", "cos", "dtw", "dtw_pub", "sea", "conv", "conv_demo", "fit_s")


def _flow_figure(shape: str, methods: list[str], results: dict[str, dict[str, Any]], out: Path, progress: bool) -> None:
    """One panel per method: flow field, energy level sets, train/test demos, reproductions
    from the test starts (cut, and marked, where they leave the frame)."""
    demos = oc.data.lasa(shape)
    train, test = demos[:4], demos[4:7]
    allx = np.vstack([d.x for d in demos])
    gx, gy, pts = grid_2d(allx.min(0), allx.max(0), 60, margin=0.12)
    lo, hi = np.array([gx[0], gy[0]]), np.array([gx[-1], gy[-1]])
    fig, axs = plt.subplots(1, len(methods), figsize=(4.6 * len(methods), 5.0), squeeze=False, layout="constrained")
    for ax, m in zip(axs[0], methods):
        stage(f"flow field of {shape}: fitting {METHODS[m][2]}", progress)
        pol = make_policy(m)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            pol.fit(train)
        plot_flow_field(ax, gx, gy, pol.f(pts), pol.energy(pts) if pol.has_energy else None)
        fig.colorbar(ax.collections[0], ax=ax, location="bottom", shrink=0.8, pad=0.02, label="log10 of the speed in mm/s")
        for d in train:
            ax.plot(d.x[:, 0], d.x[:, 1], color="0.6", lw=1.0)
        for i, d in enumerate(test):
            ax.plot(d.x[:, 0], d.x[:, 1], color="tab:blue", lw=1.0)
            path = pol.rollout(d.x[0], d.duration / (d.T - 1), 3 * d.T, tol=1.0, **EULER).path(0)
            outside = np.flatnonzero(np.any((path < lo) | (path > hi), axis=1))
            if outside.size:  # a diverging reproduction: drawn to the frame, marked there
                path = path[: outside[0]]
                ax.plot(*path[-1], "rx", ms=9, mew=2, label="leaves the frame" if i == 0 else None)
            ax.plot(path[:, 0], path[:, 1], "r", lw=1.5)
        ax.plot(*pol.attractor, "w*", ms=10)
        r = results.get(m, {})
        note = f"\nRMSE {r['rmse']:.2f} mm/s, settled {r['n_conv']}/48" if "rmse" in r else ""
        ax.set_title(METHODS[m][2] + note, fontsize=10)
        ax.set_xlabel("x1 [mm]")
        ax.set_ylabel("x2 [mm]")
        if any(t.get_label() == "leaves the frame" for t in ax.lines):
            ax.legend(loc="lower left", fontsize=8)
    fig.suptitle(f"LASA {shape}: train (grey), test (blue), reproductions from the test starts (red), target (star)")
    save_figure(fig, out)


def _summary(results: list[dict[str, Any]], methods: list[str]) -> dict[str, dict[str, Any]]:
    """Mean over the single-pattern shapes that ran, per method."""
    single = set(single_pattern_names())
    summary: dict[str, dict[str, Any]] = {}
    for m in methods:
        rs = [r for r in results if r["method"] == m and r["shape"] in single and "error" not in r]
        if rs:
            summary[m] = {k: float(np.mean([r[k] for r in rs])) for k in SUMMARY_KEYS}
            summary[m]["shapes_all_settled"] = int(sum(r["conv"] == 1.0 and r["conv_demo"] == 1.0 for r in rs))
            summary[m]["n_shapes"] = len(rs)
    return summary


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
        horizon: length of the settling rollouts (no freezing), in multiples of a demo's number of samples.
        figure_shapes: comma-separated shapes drawn as flow fields (empty: none).
        progress: show progress on stderr.
    """
    names = single_pattern_names() + multi_model_names() if shapes == "all" else [s for s in shapes.split(",") if s]
    meths = [m for m in methods.split(",") if m]
    stage(f"LASA benchmark: {len(names)} shape(s) x {len(meths)} method(s) on {workers} worker(s)", progress)
    results = run_benchmark(names, meths, max_workers=workers, horizon=horizon, progress=progress)
    text = format_tables(results, meths)
    (out_dir / "tables.txt").write_text(text + "\n")
    for s in [s for s in figure_shapes.split(",") if s]:
        _flow_figure(s, meths, {r["method"]: r for r in results if r["shape"] == s and "error" not in r}, out_dir / f"flow_{s}.png", progress)
    summary = _summary(results, meths)
    n_single = len([s for s in names if s in set(single_pattern_names())])
    stage(f"mean over {n_single} single-pattern shape(s); settled: inside 1 mm and slower than 1 mm/s at the end", progress)
    for m, v in summary.items():
        stage(f"  {METHODS[m][2]:9s} RMSE {v['rmse']:6.2f} mm/s  cos {v['cos']:.3f}  DTWD (ds-opt) {v['dtw_pub']:7.0f} mm  "
              f"settled {v['conv']:.3f}  all settled on {v['shapes_all_settled']}/{v['n_shapes']} shapes  fit {v['fit_s']:.1f} s", progress)
    flat = {f"{m}/{k}": v for m, d in summary.items() for k, v in d.items()}
    return {"shapes": names, "methods": meths, **flat, "mean_single_pattern": summary, "results": results}
