"""Fig. 3: DMP whose forcing term is encoded by a GMM on [s, f] and retrieved by GMR."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import numpy as np

import occtrl as oc
from occtrl.models import DMP
from occtrl.options import Range
from occtrl.viz.plots import plot_band, plot_gaussians, plt, save_figure

from ._domains import N_LASA_DEMOS, SHAPE

NAME = "dmp_gmr"
DESCRIPTION = "Fig. 3: DMP with GMR forcing terms (GMM on phase and forcing), against LWR forcing with as many RBFs"


def _forcing_targets(dmp: DMP, demos: oc.data.Demos) -> tuple[np.ndarray, np.ndarray]:
    """Phase and forcing-term targets of eq. (12), recomputed here from the demos (the data
    the GMM is fitted on), in normalized time and amplitude."""
    S, F = [], []
    for d in demos:
        tau = d.duration
        x, dx, ddx = d.x, d.derivative(1, given=False) * tau, d.derivative(2, given=False) * tau**2
        a = x[-1] - x[0]
        S.append(np.exp(-dmp.alpha * (d.t - d.t[0]) / tau))
        F.append((ddx - dmp.stiffness * (x[-1] - x) + dmp.damping * dx) / a)
    return np.concatenate(S), np.vstack(F)


def _figure(
    out_dir: Path, *, demos: oc.data.Demos, f: np.ndarray, fc: np.ndarray, fm: np.ndarray, gdmp: DMP, gx: list[np.ndarray], ldmp: DMP,
    lx: list[np.ndarray], n_components: int, new_goal: np.ndarray, s: np.ndarray, shape: str, sq: np.ndarray, xn: np.ndarray,
) -> None:
    """Fig. 3: reproductions, the forcing-term GMM and its GMR against the LWR forcing, per dimension."""
    fig, axes = plt.subplots(1, 4, figsize=(19, 4.4), gridspec_kw={"width_ratios": [1.25, 1, 1, 1]})
    ax = axes[0]
    for i, d in enumerate(demos):
        ax.plot(d.x[:, 0], d.x[:, 1], color="0.6", lw=2.5, alpha=0.7, label="demonstrations" if i == 0 else None)
        ax.plot(lx[i][:, 0], lx[i][:, 1], color="tab:blue", lw=1, ls="--", label=f"DMP, LWR forcing (K = {ldmp.n_basis})" if i == 0 else None)
        ax.plot(gx[i][:, 0], gx[i][:, 1], color="tab:red", lw=1.3, label=f"DMP, GMR forcing (K = {n_components})" if i == 0 else None)
    ax.plot(xn[:, 0], xn[:, 1], color="tab:purple", lw=1.3, label="GMR DMP, new goal")
    ax.plot(*new_goal, "*", color="tab:purple", ms=12)
    ax.set_xlabel("x1 [mm]")
    ax.set_ylabel("x2 [mm]")
    ax.set_aspect("equal")
    ax.legend(fontsize=7, loc="best")
    ax.set_title(f"LASA {shape}: reproductions from each demo's start", fontsize=9)
    for j in range(2):
        ax = axes[1 + j]
        ax.plot(s, f[:, j], ".", color="0.6", ms=2, label="targets of eq. (12)")
        plot_gaussians(ax, gdmp.gmm_.means_, gdmp.gmm_.full_covariances_, dims=(0, 1 + j), color="tab:green", alpha=0.3, label="GMM on [s, f]")
        plot_band(ax, sq, fm[:, j], np.sqrt(fc[:, j, j]), color="tab:red", label="GMR f(s), 1 s.d.")
        ax.set_xlabel("phase s [-]")
        ax.set_ylabel(f"forcing f{j + 1} [-] (normalized)")
        lo, hi = np.percentile(f[:, j], [0.5, 99.5])  # finite differences spike at the ends
        ax.set_ylim(lo - 0.15 * (hi - lo), hi + 0.15 * (hi - lo))
        ax.invert_xaxis()  # time runs left to right
        ax.grid(alpha=0.3)
        ax.set_title(f"forcing term of x{j + 1} against the phase", fontsize=9)
        if j == 0:
            ax.legend(fontsize=7, loc="best")
    ax = axes[3]
    tt = demos[0].t
    sp = gdmp.phase(tt - tt[0], demos[0].duration)
    mu_s, var_s = gdmp.gmm_.means_[:, 0], gdmp.gmm_.full_covariances_[:, 0, 0]
    h = gdmp.gmm_.weights_ * np.exp(-0.5 * (sp[:, None] - mu_s) ** 2 / var_s) / np.sqrt(var_s)
    h /= h.sum(axis=1, keepdims=True)
    colors = plt.cm.viridis(np.linspace(0, 0.9, n_components))
    for k in range(n_components):
        ax.plot(tt, h[:, k], color=colors[k], lw=1.3)
    ax.plot(tt, sp, "k--", lw=1.2, label="phase s(t)")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(r"activation $h_k(s(t))$, phase [-]")
    ax.set_title("GMR weights: RBFs placed and sized by EM", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    save_figure(fig, out_dir / "dmp_gmr.png")


def run(
    out_dir: Path,
    shape: Annotated[str, SHAPE] = "Snake",
    n_demos: Annotated[int, N_LASA_DEMOS] = 5,
    n_components: Annotated[int, Range(1, 50)] = 8,
    T: Annotated[int, Range(20, 2000)] = 300,
) -> dict[str, Any]:
    """GMR-forcing DMP (``n_components`` Gaussians) and LWR-forcing DMP (as many RBFs) on
    ``n_demos`` LASA demos resampled to ``T`` samples; rollouts from every demo's start
    to the common goal.

    Args:
        shape: LASA shape.
        n_demos: number of LASA demonstrations used.
        n_components: Gaussians of the forcing-term GMM (and RBFs of the LWR DMP).
        T: samples per demo.
    """
    demos = oc.data.lasa(shape)[:n_demos].resample(T)
    gdmp = DMP(forcing="gmr", n_components=n_components).fit(demos)
    ldmp = DMP(n_basis=max(2, n_components), regression="lwr").fit(demos)
    s, f = _forcing_targets(gdmp, demos)

    def reproduce(dmp: DMP) -> tuple[list[np.ndarray], float, float]:
        xs = [dmp.rollout(T, start=d.x[0], goal=d.x[-1], tau=d.duration) for d in demos]
        rmse = float(np.sqrt(np.mean([np.mean(np.sum((x - d.x) ** 2, axis=1)) for x, d in zip(xs, demos)])))
        goal = float(max(np.linalg.norm(x[-1] - d.x[-1]) for x, d in zip(xs, demos)))
        return xs, rmse, goal

    gx, g_rmse, g_goal = reproduce(gdmp)
    lx, l_rmse, _ = reproduce(ldmp)
    # generalization: a new goal 10 mm from the demonstrated one (amplitude scaling stretches
    # each dimension by its new start-goal distance)
    new_goal = demos[0].x[-1] + np.array([8.0, -6.0])
    xn = gdmp.rollout(T, start=demos[0].x[0], goal=new_goal)
    new_goal_err = float(np.linalg.norm(xn[-1] - new_goal))
    sq = np.linspace(s.min(), 1.0, 300)
    fm, fc = gdmp.gmm_.regress(sq[:, None], in_dims=[0], out_dims=[1, 2])
    fit_rmse = float(np.sqrt(np.mean((gdmp.gmm_.regress(s[:, None], in_dims=[0], out_dims=[1, 2])[0] - f) ** 2)))

    _figure(
        out_dir, demos=demos, f=f, fc=fc, fm=fm, gdmp=gdmp, gx=gx, ldmp=ldmp, lx=lx, n_components=n_components, new_goal=new_goal, s=s, shape=shape,
        sq=sq, xn=xn,
    )
    return {
        "gmr_rmse_mm": g_rmse,
        "lwr_rmse_mm": l_rmse,
        "gmr_over_lwr": g_rmse / l_rmse,
        "goal_error_mm": g_goal,
        "new_goal_error_mm": new_goal_err,
        "forcing_fit_rmse": fit_rmse,  # normalized forcing units
    }
