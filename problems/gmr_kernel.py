"""Fig. 6: GMR from one Gaussian (linear regression) to a Gaussian per datapoint (kernel regression)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import numpy as np

import occtrl as oc
from occtrl.exceptions import InputError
from occtrl.options import Range
from occtrl.viz.plots import plot_band, plot_gaussians, plt, save_figure

from ._domains import N_LASA_DEMOS, SHAPE

NAME = "gmr_kernel"
DESCRIPTION = "Fig. 6: GMR with K = 1 (linear regression), a few, and one Gaussian per datapoint (kernel regression)"


def run(
    out_dir: Path,
    shape: Annotated[str, SHAPE] = "Snake",
    n_demos: Annotated[int, N_LASA_DEMOS] = 3,
    n_few: Annotated[int, Range(1, 20)] = 5,
    step: Annotated[int, Range(1, 200)] = 20,
    bandwidth_s: Annotated[float, Range(0.001, 10.0)] = 0.15,
) -> dict[str, Any]:
    """1-D input (time, s) and 1-D output (x2, mm) from ``n_demos`` LASA demos, one sample in
    ``step``. Panels: K = 1, K = ``n_few`` (EM), K = N (a Gaussian of covariance
    ``diag(bandwidth_s^2, s_x^2)`` centred on each datapoint: Nadaraya-Watson regression).

    Args:
        shape: LASA shape.
        n_demos: number of LASA demonstrations used.
        n_few: Gaussians of the middle panel.
        step: use one sample in step of each demo.
        bandwidth_s: kernel width in time of the kernel regression [s].
    """
    demos = oc.data.lasa(shape)[:n_demos]
    data = np.concatenate([np.column_stack([d.t[::step], d.x[::step, 1]]) for d in demos])
    t, y = data[:, 0], data[:, 1]
    N = len(data)
    if n_few > N:
        raise InputError(f"option n_few={n_few}: more Gaussians than the {N} datapoints (lower step or raise n_demos)")
    tq = np.linspace(t.min(), t.max(), 400)

    one = oc.models.GMM(1, reg=0.0).fit(data)  # reg = 0: exactly the least-squares line
    few = oc.models.GMM(n_few, init="kbins", random_state=0).fit(data)
    # kernel regression as a GMM: equal weights, a Gaussian on every datapoint, diagonal
    # covariance (no input-output correlation, so each component predicts its own datapoint)
    sx = 0.1 * float(np.std(y))  # output spread of each kernel (mm): only widens the band
    kern = oc.models.GMM.from_params(np.full(N, 1.0 / N), data, np.tile(np.diag([bandwidth_s**2, sx**2]), (N, 1, 1)))
    models = [("K = 1 (linear regression)", one), (f"K = {n_few}", few), (f"K = N = {N} (kernel regression)", kern)]
    preds = [m.regress(tq, in_dims=[0], out_dims=[1]) for _, m in models]
    fits = [m.regress(t, in_dims=[0], out_dims=[1])[0][:, 0] for _, m in models]

    # independent references: least squares line, Nadaraya-Watson with a Gaussian kernel
    slope, icpt = np.polyfit(t, y, 1)
    err_ls = float(np.max(np.abs(preds[0][0][:, 0] - (slope * tq + icpt))))
    w = np.exp(-0.5 * ((tq[:, None] - t[None]) / bandwidth_s) ** 2)
    nw = (w @ y) / w.sum(axis=1)
    err_nw = float(np.max(np.abs(preds[2][0][:, 0] - nw)))
    rmse = [float(np.sqrt(np.mean((f - y) ** 2))) for f in fits]

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), sharey=True)
    for ax, (title, m), (mean, cov), r in zip(axes, models, preds, rmse):
        ax.plot(t, y, ".", color="0.55", ms=4, label="datapoints")
        if m.n_components <= 20:
            plot_gaussians(ax, m.means_, m.full_covariances_, color="tab:green", alpha=0.25, label="GMM (1 s.d.)")
        else:
            plot_gaussians(ax, m.means_, m.full_covariances_, color="tab:green", alpha=0.1, label="GMM (1 s.d.)")
        plot_band(ax, tq, mean[:, 0], np.sqrt(cov[:, 0, 0]), color="tab:red", label="GMR mean, 1 s.d.")
        ax.set_title(f"{title}\nRMSE {r:.2f} mm", fontsize=10)
        ax.set_xlabel("time t [s] (input)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("position x2 [mm] (output)")
    axes[0].legend(fontsize=8, loc="lower left")
    axes[0].set_xlim(t.min() - 0.3, t.max() + 0.3)
    fig.suptitle(f"GMR on LASA {shape} (x2 over time, {n_demos} demos): from one Gaussian to kernel regression", fontsize=11, y=1.03)
    save_figure(fig, out_dir / "gmr_kernel.png")
    return {
        "n_datapoints": N,
        "rmse_k1_mm": rmse[0],
        "rmse_few_mm": rmse[1],
        "rmse_kernel_mm": rmse[2],
        "k1_vs_least_squares_max_mm": err_ls,
        "kernel_vs_nadaraya_watson_max_mm": err_nw,
    }
