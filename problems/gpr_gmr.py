"""Fig. 8: GPR against GMR on time-based 2-D trajectories with a missing portion."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import numpy as np

import occtrl as oc
from occtrl.exceptions import InputError
from occtrl.models import GMM, GPR
from occtrl.options import Range
from occtrl.viz.plots import plot_band, plot_gaussians, plt, save_figure

from ._domains import N_LASA_DEMOS, SHAPE

NAME = "gpr_gmr"
DESCRIPTION = "Fig. 8: GPR (confidence of the mean, diagonal) against GMR (variation, full covariance) with missing data"


def _figure(
    out_dir: Path, *, X: np.ndarray, demos: oc.data.Demos, dur: float, g_mean: np.ndarray, g_std: np.ndarray, gap_end: float, gap_start: float,
    gmm: GMM, in_gap: np.ndarray, keep: np.ndarray, m_cov: np.ndarray, m_mean: np.ndarray, m_std: np.ndarray, n_components: int, n_demos: int,
    shape: str, t: np.ndarray, tq: np.ndarray,
) -> None:
    """Fig. 8: GPR and GMR over time per dimension (the gap shaded) and in the plane, with their covariances."""
    fig, axes = plt.subplots(2, 3, figsize=(15, 8.5), gridspec_kw={"width_ratios": [1, 1, 1.1]})
    for r, (name, mean, sd, cov) in enumerate(
        [("GPR", g_mean, np.column_stack([g_std, g_std]), None), (f"GMR (K = {n_components})", m_mean, m_std, m_cov)]
    ):
        col = "tab:blue" if r == 0 else "tab:green"
        for j in range(2):
            ax = axes[r, j]
            ax.axvspan(gap_start * dur, gap_end * dur, color="0.92", label="missing data")
            ax.plot(t, X[:, j], ".", color="0.4", ms=3, label="datapoints")
            plot_band(ax, tq, mean[:, j], sd[:, j], color=col, label=f"{name} mean, 1 s.d.")
            if r == 1:
                plot_gaussians(ax, gmm.means_, gmm.full_covariances_, dims=(0, 1 + j), color="tab:green", alpha=0.15)
            ax.set_xlabel("time t [s]")
            ax.set_ylabel(f"x{j + 1} [mm]")
            ax.set_title(f"{name}: x{j + 1}(t)", fontsize=10)
            ax.grid(alpha=0.3)
            if j == 0:
                ax.legend(fontsize=8, loc="best")
        ax = axes[r, 2]
        for d in demos:
            ax.plot(d.x[keep, 0], d.x[keep, 1], ".", color="0.4", ms=3)
        covs = np.stack([np.diag([g_std[n] ** 2] * 2) for n in range(len(tq))]) if cov is None else cov
        idx = np.arange(0, len(tq), 8)
        plot_gaussians(ax, mean[idx], covs[idx], color=col, alpha=0.2)
        ax.plot(mean[:, 0], mean[:, 1], color=col, lw=2)
        ax.plot(mean[in_gap, 0], mean[in_gap, 1], color="k", lw=2, ls=":", label="over the missing portion")
        ax.set_xlabel("x1 [mm]")
        ax.set_ylabel("x2 [mm]")
        ax.set_aspect("equal")
        ax.legend(fontsize=8)
        ax.set_title(f"{name} in the x1-x2 plane ({'diagonal' if r == 0 else 'full'} covariances, 1 s.d.)", fontsize=10)
    fig.suptitle(f"LASA {shape}, {n_demos} demos, {int(100 * gap_start)}-{int(100 * gap_end)} % of the time removed", fontsize=12)
    fig.tight_layout()
    save_figure(fig, out_dir / "gpr_gmr.png")


def run(
    out_dir: Path,
    shape: Annotated[str, SHAPE] = "Angle",
    n_demos: Annotated[int, N_LASA_DEMOS] = 4,
    T: Annotated[int, Range(10, 300)] = 60,
    n_components: Annotated[int, Range(1, 20)] = 4,
    gap_start: Annotated[float, Range(0.0, 1.0)] = 0.35,
    gap_end: Annotated[float, Range(0.0, 1.0)] = 0.6,
) -> dict[str, Any]:
    """``n_demos`` LASA demos resampled to ``T`` samples on a common time base; samples with
    normalized time in [``gap_start``, ``gap_end``) are removed. GPR (RBF kernel, noise and
    hyperparameters by marginal likelihood, on data centred by its mean) and GMR
    (``n_components`` Gaussians on [t, x1, x2]) both predict [x1, x2] from t.

    Args:
        shape: LASA shape.
        n_demos: number of LASA demonstrations used.
        T: samples per demo.
        n_components: Gaussians of the GMM.
        gap_start: start of the removed portion, as a fraction of the duration.
        gap_end: end of the removed portion (> gap_start).
    """
    if not gap_end - gap_start >= 0.0 or gap_end - gap_start > 0.8:
        raise InputError(f"options gap_start={gap_start:g}, gap_end={gap_end:g}: need gap_start <= gap_end and a gap of at most 0.8")
    demos = oc.data.lasa(shape)[:n_demos]
    dur = float(np.mean([d.duration for d in demos]))
    demos = oc.data.Demos([oc.data.Demo(np.linspace(0.0, dur, T), d.resample(T).x) for d in demos])
    t_all = demos[0].t
    keep = (t_all < gap_start * dur) | (t_all >= gap_end * dur)
    data = np.vstack([np.column_stack([d.t[keep], d.x[keep]]) for d in demos])
    t, X = data[:, 0], data[:, 1:]
    tq = np.linspace(0.0, dur, 200)
    in_gap = (tq >= gap_start * dur) & (tq < gap_end * dur)

    center = X.mean(axis=0)  # GPR's zero prior mean: far from data it returns to the average
    gpr = GPR("rbf", random_state=0, n_restarts=2).fit(t[:, None], X - center)
    g_mean, g_std = gpr.predict(tq[:, None], return_std=True)
    g_mean = g_mean + center
    gmm = GMM(n_components, init="kbins", random_state=0).fit(data, lengths=[int(keep.sum())] * n_demos)
    m_mean, m_cov = gmm.regress(tq, in_dims=[0], out_dims=[1, 2])

    # what the demos show: spread across demos at the observed times
    spread = np.std(np.stack([d.x for d in demos]), axis=0)[keep].mean(axis=0)  # (2,) mm
    obs = ~in_gap
    demo_mean = np.mean(np.stack([d.x for d in demos]), axis=0)
    dm = np.column_stack([np.interp(tq, t_all, demo_mean[:, j]) for j in range(2)])
    g_rmse = float(np.sqrt(np.mean(np.sum((g_mean - dm)[obs] ** 2, axis=1))))
    m_rmse = float(np.sqrt(np.mean(np.sum((m_mean - dm)[obs] ** 2, axis=1))))
    m_std = np.sqrt(np.einsum("nii->ni", m_cov))
    corr = m_cov[:, 0, 1] / (m_std[:, 0] * m_std[:, 1])
    gap_ratio = float(g_std[in_gap].max() / g_std[obs].mean())

    _figure(
        out_dir, X=X, demos=demos, dur=dur, g_mean=g_mean, g_std=g_std, gap_end=gap_end, gap_start=gap_start, gmm=gmm, in_gap=in_gap, keep=keep,
        m_cov=m_cov, m_mean=m_mean, m_std=m_std, n_components=n_components, n_demos=n_demos, shape=shape, t=t, tq=tq,
    )
    return {
        "gpr_rmse_observed_mm": g_rmse,
        "gmr_rmse_observed_mm": m_rmse,
        "gpr_std_gap_over_observed": gap_ratio,
        "gpr_std_observed_mm": float(g_std[obs].mean()),
        "gmr_std_observed_mm": float(m_std[obs].mean()),
        "demo_spread_mm": float(spread.mean()),
        "gmr_max_abs_correlation": float(np.max(np.abs(corr))),
        "gpr_kernel": repr(gpr.kernel_),
    }
