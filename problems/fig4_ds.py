"""Chapter Fig. 4: Snake, first 5 demos, the reproduction (red) and the flow field at four
time steps (rows) of DMP (K = 12), LQT + HSMM (K = 7), SEDS + GMR (K = 8), CLF-DM + GMR
(K = 5) and the diffeomorphic DS.

The first two columns have time-varying fields: for the DMP, the acceleration towards the
moving attractor point ``y_t = g + a f(s_t) / kp`` (isotropic, energy ``|x - y_t|^2``); for
LQT + HSMM, the acceleration ``k_t - K_t [x; v_t]`` of the LQT feedback policy tracking
the HSMM's step-wise reference (full gains, energy ``(x - mu_t)^T Q_t (x - mu_t)``). The
last three are autonomous: one field, drawn with the reproduction up to each time step.
The DMP and LQT + HSMM columns are drawn when ``occtrl.models.DMP`` and
``occtrl.models.HSMM`` / ``occtrl.control.lqt`` are installed (the metrics list what was
omitted).
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path
from typing import Annotated, Any

import numpy as np

import occtrl as oc
from occtrl.ds import CLFDM, SEDS, DiffeomorphicDS, Policy, dtw
from occtrl.options import Range
from occtrl.viz.flow import grid_2d, plot_flow_field, plt, speed
from occtrl.viz.plots import save_figure

from ._domains import N_LASA_DEMOS, SHAPE

NAME = "fig4_ds"
DESCRIPTION = "Chapter Fig. 4: Snake flow fields of DMP, LQT+HSMM, SEDS+GMR, CLF-DM+GMR, diffeomorphism at four time steps"
FRACS = (0.25, 0.5, 0.75, 1.0)


def _dmp_panel(demos: oc.data.Demos, K: int, pts: np.ndarray) -> dict[str, Any] | None:
    DMP = getattr(oc.models, "DMP", None)
    if DMP is None:
        return None
    dmp = DMP(n_basis=K).fit(demos)
    r = dmp.rollout(full=True)
    a = dmp.goal_ - dmp.start_ if dmp.scaling == "amplitude" else np.ones_like(dmp.goal_)
    fields = []
    for fr in FRACS:
        i = int(fr * (len(r.t) - 1))
        y = dmp.goal_ + a * dmp.forcing_term(np.array([r.s[i]]))[0] / dmp.stiffness  # moving attractor point
        acc = (dmp.stiffness * (y - pts) - dmp.damping * dmp.tau_ * r.dx[i]) / dmp.tau_**2
        fields.append((acc, ((pts - y) ** 2).sum(1), i))
    return {"fields": fields, "path": r.x}


def _hsmm_lqt_panel(demos: oc.data.Demos, K: int, pts: np.ndarray, every: int = 5) -> dict[str, Any] | None:
    HSMM = getattr(oc.models, "HSMM", None)
    lqt = getattr(oc.control, "lqt", None)
    if HSMM is None or lqt is None:
        return None
    seqs = [d.x[::every] for d in demos]
    hsmm = HSMM(n_states=K, random_state=0).fit(seqs)
    dt = every * float(np.mean([d.duration / (d.T - 1) for d in demos]))
    T = int(np.mean([len(q) for q in seqs]))
    ref = hsmm.reference(T, dt=dt)
    system = oc.control.Integrator(dim=2, order=2, dt=dt)
    x0 = np.r_[np.mean([q[0] for q in seqs], axis=0), 0.0, 0.0]
    sol = lqt(system, ref.embed(4, system.position_dims()), R=1e-6, x0=x0)
    fields = []
    for fr in FRACS:
        i = min(int(fr * (T - 1)), T - 2)
        states = np.column_stack([pts, np.repeat(sol.x[i, 2:][None], len(pts), 0)])
        acc = sol.k[i][None] - states @ sol.K[i].T  # u = k_t - K_t x
        diff = pts - ref.mu[i, :2]
        fields.append((acc, np.einsum("ni,ij,nj->n", diff, ref.Q[i, :2, :2], diff), i))
    return {"fields": fields, "path": sol.x[:, :2]}


def _panel_rows(policy: Policy, demos: oc.data.Demos, gx: np.ndarray, gy: np.ndarray, pts: np.ndarray) -> dict[str, Any]:
    vel = policy.f(pts)
    energy = policy.energy(pts) if policy.has_energy else None
    x0 = np.mean([d.x[0] for d in demos], axis=0)
    dt = float(np.mean([d.duration / (d.T - 1) for d in demos]))
    T = demos[0].T - 1
    run = policy.rollout(x0, dt, 3 * T, tol=0.5)
    return {"vel": vel, "energy": energy, "path": run.path(0), "steps": int(run.steps[0]), "converged": bool(run.converged[0])}


def _figure(
    out_dir: Path, *, demos: oc.data.Demos, fracs: tuple[float, ...], gx: np.ndarray, gy: np.ndarray, n_demos: int,
    panels: dict[str, dict[str, Any]], shape: str,
) -> None:
    """The grid of flow fields: one column per method, one row per time step, a speed colour bar per method."""
    fig, axs = plt.subplots(len(fracs), len(panels), figsize=(4.2 * len(panels), 4.3 * len(fracs)), squeeze=False, layout="constrained")
    for j, (name, p) in enumerate(panels.items()):
        path = p["path"]
        # one colour scale per method (its speeds differ by orders of magnitude from the others')
        vels = [f[0] for f in p["fields"]] if "fields" in p else [p["vel"]]
        vmin, vmax = np.quantile(np.concatenate([speed(v) for v in vels]), [0.005, 0.995])
        for i, fr in enumerate(fracs):
            ax = axs[i, j]
            if "fields" in p:  # time-varying field (DMP, LQT + HSMM) at this step
                vel, energy, n = p["fields"][i]
            else:
                vel, energy, n = p["vel"], p["energy"], max(1, int(fr * (len(path) - 1)))
            mesh = plot_flow_field(ax, gx, gy, vel, energy, vmin=vmin, vmax=vmax)
            for d in demos:
                ax.plot(d.x[:, 0], d.x[:, 1], color="0.6", lw=1.0)
            ax.plot(path[: n + 1, 0], path[: n + 1, 1], "r", lw=2.0)
            ax.plot(path[n, 0], path[n, 1], "ro", ms=5)
            ax.tick_params(labelsize=7)
            if i < len(fracs) - 1:
                ax.set_xticklabels([])
            else:
                ax.set_xlabel("x1 [mm]", fontsize=8)
            if j > 0:
                ax.set_yticklabels([])
            else:
                ax.set_ylabel(f"t = {fr:.2f} T\nx2 [mm]", fontsize=8)
            if i == 0:
                ax.set_title(name, fontsize=10)
            if i == len(fracs) - 1:
                bar = fig.colorbar(mesh, ax=axs[:, j], orientation="horizontal", fraction=0.02, aspect=30)
                bar.set_label(f"speed [mm/s] ({name.split(' ')[0]})", fontsize=8)
                bar.ax.tick_params(labelsize=7, which="both")
    fig.suptitle(f"LASA {shape}, first {n_demos} demos: flow fields (colour: speed; white: energy levels)")
    save_figure(fig, out_dir / "fig4_ds.png")


def run(
    out_dir: Path,
    shape: Annotated[str, SHAPE] = "Snake",
    n_demos: Annotated[int, N_LASA_DEMOS] = 5,
    grid: Annotated[int, Range(10, 300)] = 70,
    seds_k: Annotated[int, Range(1, 20)] = 8,
    clf_k: Annotated[int, Range(1, 20)] = 5,
    dmp_k: Annotated[int, Range(2, 100)] = 12,
    hsmm_k: Annotated[int, Range(1, 30)] = 7,
) -> dict[str, Any]:
    """Fig. 4 of the chapter: the flow fields of five movement representations fitted on the
    same demonstrations, at four times of a reproduction (time-varying fields for the DMP
    and LQT + HSMM, autonomous fields for SEDS, CLF-DM and the diffeomorphism).

    Args:
        shape: LASA shape.
        n_demos: number of LASA demonstrations used.
        grid: grid points per axis of the flow fields.
        seds_k: Gaussians of SEDS.
        clf_k: Gaussians of the CLF-DM's GMR.
        dmp_k: basis functions of the DMP.
        hsmm_k: HSMM states.
    """
    demos = oc.data.lasa(shape)[:n_demos]
    allx = np.vstack([d.x for d in demos])
    gx, gy, pts = grid_2d(allx.min(0), allx.max(0), grid, margin=0.12)
    methods = {
        f"SEDS+GMR (K={seds_k})": SEDS(n_components=seds_k),
        f"CLF-DM+GMR (K={clf_k})": CLFDM(n_components=clf_k),
        "Diffeomorphism": DiffeomorphicDS(),
    }
    panels, metrics, omitted = {}, {}, []
    for name, make in ((f"DMP (K={dmp_k})", lambda: _dmp_panel(demos, dmp_k, pts)),
                       (f"LQT+HSMM (K={hsmm_k})", lambda: _hsmm_lqt_panel(demos, hsmm_k, pts))):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t0 = time.perf_counter()
            p = make()
        if p is None:
            omitted.append(name)
            continue
        panels[name] = p
        metrics[name] = {"fit_s": time.perf_counter() - t0, "final_distance_mm": float(np.linalg.norm(p["path"][-1] - demos[0].x[-1]))}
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
    fracs = FRACS
    _figure(out_dir, demos=demos, fracs=fracs, gx=gx, gy=gy, n_demos=n_demos, panels=panels, shape=shape)
    np.savez(out_dir / "fig4_ds.npz", gx=gx, gy=gy, **{f"path_{k}": p["path"] for k, p in enumerate(panels.values())})
    return {"shape": shape, "n_demos": n_demos, "panels": list(panels), "methods": metrics, "omitted": omitted}
