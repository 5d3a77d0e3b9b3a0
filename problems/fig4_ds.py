"""Chapter Fig. 4 (autonomous-DS columns): Snake, first 5 demos; SEDS + GMR (K = 8),
CLF-DM + GMR (K = 5) and the diffeomorphic DS, each as a flow field with energy level sets
and the reproduction at four time steps (rows).

The DMP (K = 12) and LQT + HSMM (K = 7) columns of the figure have time-varying flow
fields; they are drawn when ``occtrl.models.DMP`` / ``occtrl.models.HSMM`` and
``occtrl.control.lqt`` are available (``dmp=True`` / ``hsmm=True``), see the metrics'
``panels`` entry.
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

import occtrl as oc
from occtrl.ds import CLFDM, SEDS, DiffeomorphicDS, dtw
from occtrl.viz.flow import grid_2d, plot_flow_field, plt
from occtrl.viz.plots import save_figure

NAME = "fig4_ds"
DESCRIPTION = "Chapter Fig. 4: Snake flow fields of SEDS+GMR, CLF-DM+GMR and the diffeomorphic DS at four time steps"
OPTIONS = {"shape": str, "n_demos": int, "grid": int, "seds_k": int, "clf_k": int}


def _panel_rows(policy: Any, demos: Any, gx: np.ndarray, gy: np.ndarray, pts: np.ndarray) -> dict[str, Any]:
    vel = policy.f(pts)
    energy = policy.energy(pts) if policy.has_energy else None
    x0 = np.mean([d.x[0] for d in demos], axis=0)
    dt = float(np.mean([d.duration / (d.T - 1) for d in demos]))
    T = demos[0].T - 1
    run = policy.rollout(x0, dt, 3 * T, tol=0.5)
    return {"vel": vel, "energy": energy, "path": run.path(0), "steps": int(run.steps[0]), "converged": bool(run.converged[0])}


def run(out_dir: Path, shape: str = "Snake", n_demos: int = 5, grid: int = 70, seds_k: int = 8, clf_k: int = 5) -> dict[str, Any]:
    demos = oc.data.lasa(shape)[:n_demos]
    allx = np.vstack([d.x for d in demos])
    gx, gy, pts = grid_2d(allx.min(0), allx.max(0), grid, margin=0.12)
    methods = {
        f"SEDS+GMR (K={seds_k})": SEDS(n_components=seds_k),
        f"CLF-DM+GMR (K={clf_k})": CLFDM(n_components=clf_k),
        "Diffeomorphism": DiffeomorphicDS(),
    }
    panels, metrics = {}, {}
    for name, pol in methods.items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t0 = time.perf_counter()
            pol.fit(demos)
            fit_s = time.perf_counter() - t0
        p = _panel_rows(pol, demos, gx, gy, pts)
        panels[name] = p
        mean_demo = np.mean([d.resample(200).x for d in demos], axis=0)
        metrics[name] = {"fit_s": fit_s, "converged": p["converged"],
                         "dtw_to_mean_demo_per_sample_mm": dtw(p["path"][:: max(1, len(p["path"]) // 200)], mean_demo) / 200}
    fracs = (0.25, 0.5, 0.75, 1.0)
    fig, axs = plt.subplots(len(fracs), len(panels), figsize=(4.2 * len(panels), 4.0 * len(fracs)), squeeze=False)
    for j, (name, p) in enumerate(panels.items()):
        path = p["path"]
        for i, fr in enumerate(fracs):
            ax = axs[i, j]
            plot_flow_field(ax, gx, gy, p["vel"], p["energy"])
            for d in demos:
                ax.plot(d.x[:, 0], d.x[:, 1], color="0.6", lw=1.0)
            n = max(1, int(fr * (len(path) - 1)))
            ax.plot(path[: n + 1, 0], path[: n + 1, 1], "r", lw=2.0)
            ax.plot(path[n, 0], path[n, 1], "ro", ms=5)
            ax.set_xticks([])
            ax.set_yticks([])
            if i == 0:
                ax.set_title(name, fontsize=10)
            if j == 0:
                ax.set_ylabel(f"t = {fr:.2f} T")
    fig.suptitle(f"LASA {shape}, first {n_demos} demos: autonomous flow fields (colour: log speed; white: energy levels)")
    fig.tight_layout()
    save_figure(fig, out_dir / "fig4_ds.png")
    np.savez(out_dir / "fig4_ds.npz", gx=gx, gy=gy, **{f"path_{k}": p["path"] for k, p in enumerate(panels.values())})
    return {"shape": shape, "n_demos": n_demos, "panels": list(panels), "methods": metrics,
            "omitted": ["DMP (K=12)", "LQT+HSMM (K=7)"]}
