"""ProMP conditioned on via-points, fed into LQT as a Reference (sections 3.6.1 and 4.1)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import numpy as np

import occtrl as oc
from occtrl.models import ProMP
from occtrl.options import Range
from occtrl.viz.plots import plot_band, plt, save_figure

from ._domains import POSITIVE, SEED, SHAPE

NAME = "promp_lqt"
DESCRIPTION = "ProMP conditioned on via-points -> Reference [x, dx] with full precisions -> LQT tracking"


def _figure(
    out_dir: Path, *, T: int, demos: oc.data.Demos, held_out: np.ndarray, idx: np.ndarray, mu0: np.ndarray, mu1: np.ndarray, n_basis: int,
    promp: ProMP, q: np.ndarray, samples0: np.ndarray, samples1: np.ndarray, shape: str, var0: np.ndarray, var1: np.ndarray,
    via: np.ndarray, x: np.ndarray,
) -> None:
    """The conditioned ProMP in the plane and over time, its LQT tracking, and the Reference's precision (via-points dominate)."""
    t = np.linspace(0.0, promp.duration_, T)
    fig, axes = plt.subplots(1, 4, figsize=(19, 4.6), gridspec_kw={"width_ratios": [1.2, 1, 1, 1]})
    ax = axes[0]
    for i, d in enumerate(demos):
        ax.plot(d.x[:, 0], d.x[:, 1], color="0.75", lw=1, label="demonstrations" if i == 0 else None)
    ax.plot(held_out[:, 0], held_out[:, 1], color="tab:green", lw=1.2, ls=":", label="held-out demo (via-points from it)")
    for i, s in enumerate(samples1):
        ax.plot(s[:, 0], s[:, 1], color="tab:blue", lw=0.6, alpha=0.5, label="conditioned ProMP samples" if i == 0 else None)
    ax.plot(mu0[:, 0], mu0[:, 1], "k--", lw=1.2, label="prior mean")
    ax.plot(mu1[:, 0], mu1[:, 1], color="tab:blue", lw=2, label="conditioned mean")
    ax.plot(x[:, 0], x[:, 1], color="tab:red", lw=1.6, label="LQT tracking")
    ax.plot(via[:, 0], via[:, 1], "*", color="tab:orange", ms=15, mec="k", label="via-points")
    ax.set_xlabel("x1 [mm]")
    ax.set_ylabel("x2 [mm]")
    ax.set_aspect("equal")
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=2)
    ax.set_title(f"LASA {shape}: ProMP ({n_basis} RBFs) conditioned on {len(idx)} via-points", fontsize=9)
    for j in range(2):
        ax = axes[1 + j]
        for s in samples0:
            ax.plot(t, s[:, j], color="0.7", lw=0.5)
        plot_band(ax, t, mu0[:, j], 2 * np.sqrt(var0[:, j]), color="0.4", alpha=0.2, label="prior, 2 s.d.")
        plot_band(ax, t, mu1[:, j], 2 * np.sqrt(var1[:, j]), color="tab:blue", alpha=0.3, label="conditioned, 2 s.d.")
        ax.plot(t, held_out[:, j], color="tab:green", lw=1.2, ls=":", label="held-out demo")
        ax.plot(t, x[:, j], color="tab:red", lw=1.4, label="LQT")
        ax.plot(t[idx], via[:, j], "*", color="tab:orange", ms=13, mec="k")
        ax.set_xlabel("time [s]")
        ax.set_ylabel(f"x{j + 1} [mm]")
        ax.grid(alpha=0.3)
        if j == 0:
            ax.legend(fontsize=7)
    ax = axes[3]
    ax.semilogy(t, q, color="tab:purple", lw=1.5)
    ax.plot(t[idx], q[idx], "*", color="tab:orange", ms=13, mec="k")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(r"trace of position precision [1/mm$^2$]")
    ax.set_title("Reference precision: the via-points dominate", fontsize=9)
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    save_figure(fig, out_dir / "promp_lqt.png")


def run(
    out_dir: Path,
    shape: Annotated[str, SHAPE] = "Snake",
    n_demos: Annotated[int, Range(2, 7)] = 7,
    n_basis: Annotated[int, Range(2, 100)] = 15,
    T: Annotated[int, Range(20, 2000)] = 200,
    R: Annotated[float, POSITIVE] = 1e-4,
    via_sd_mm: Annotated[float, POSITIVE] = 0.2,
    min_eigenvalue: Annotated[float, Range(0.0, 1e6)] = 1.0,
    seed: Annotated[int, SEED] = 0,
) -> dict[str, Any]:
    """A ProMP (``n_basis`` RBFs) on LASA demos 2 .. ``n_demos``; conditioned on two points
    of the held-out demo 1 (at 30 % and 65 % of the movement, standard deviation
    ``via_sd_mm``); its [x, dx] Reference tracked by recursive LQT on a double integrator
    (acceleration commands, control weight ``R``) from the training demos' mean start, at
    rest. ``min_eigenvalue`` (mm^2) floors the weight covariance: with six demos it has
    rank six, and the floor lets the movement bend locally towards a via-point instead of
    only along the six demonstrated modes.

    Args:
        shape: LASA shape.
        n_demos: LASA demonstrations (the first is held out).
        n_basis: RBFs per dimension.
        T: steps of the Reference.
        R: LQT control weight.
        via_sd_mm: standard deviation of the via-points [mm].
        min_eigenvalue: floor of the weight covariance's eigenvalues [mm^2].
        seed: random seed.
    """
    demos = oc.data.lasa(shape)[:n_demos]
    held_out = demos[0].resample(T).x
    demos = demos[1:]
    promp = ProMP(n_basis=n_basis, min_eigenvalue=min_eigenvalue).fit(demos)
    mu0, var0 = promp.mean_var(T)
    idx = np.rint(np.array([0.3, 0.65]) * (T - 1)).astype(int)
    phases = idx / (T - 1)  # on the time grid of the Reference
    via = held_out[idx]
    post = promp.condition(phases, x=via, cov=np.tile(via_sd_mm**2 * np.eye(2), (len(idx), 1, 1)))
    mu1, var1 = post.mean_var(T)
    ref = post.reference(T, order=2)
    dt = float(ref.dt)
    system = oc.control.Integrator(dim=2, order=2, dt=dt)
    x0 = np.r_[np.mean([d.x[0] for d in demos], axis=0), 0.0, 0.0]
    sol = oc.control.lqt(system, ref, R=R, x0=x0, method="recursive")
    x = sol.x[:, :2]
    samples0 = promp.sample(8, phase=T, random_state=seed)
    samples1 = post.sample(8, phase=T, random_state=seed)

    via_err_promp = float(np.max(np.linalg.norm(mu1[idx] - via, axis=1)))
    via_err_lqt = float(np.max(np.linalg.norm(x[idx] - via, axis=1)))
    sd0 = np.sqrt(var0[idx]).max()
    sd1 = np.sqrt(var1[idx]).max()
    track = float(np.sqrt(np.mean(np.sum((x - mu1) ** 2, axis=1))))
    rmse_prior = float(np.sqrt(np.mean(np.sum((mu0 - held_out) ** 2, axis=1))))
    rmse_post = float(np.sqrt(np.mean(np.sum((mu1 - held_out) ** 2, axis=1))))
    q = np.trace(ref.Q[:, :2, :2], axis1=1, axis2=2)
    prec_ratio = float(q[idx].min() / np.median(q))

    _figure(
        out_dir, T=T, demos=demos, held_out=held_out, idx=idx, mu0=mu0, mu1=mu1, n_basis=n_basis, promp=promp, q=q, samples0=samples0,
        samples1=samples1, shape=shape, var0=var0, var1=var1, via=via, x=x,
    )
    ref.save(out_dir / "reference.npz")
    return {
        "via_error_promp_mm": via_err_promp,
        "via_error_lqt_mm": via_err_lqt,
        "prior_sd_at_via_mm": float(sd0),
        "posterior_sd_at_via_mm": float(sd1),
        "lqt_vs_promp_rmse_mm": track,
        "prior_rmse_to_held_out_mm": rmse_prior,
        "posterior_rmse_to_held_out_mm": rmse_post,
        "via_precision_over_median": prec_ratio,
    }
