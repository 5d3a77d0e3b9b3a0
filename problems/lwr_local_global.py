"""Fig. 2: locally weighted regression from many local lines to one global polynomial."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import numpy as np

import occtrl as oc
from occtrl.models import LWR
from occtrl.models.basis import RadialBasis
from occtrl.options import Range
from occtrl.viz.plots import plt, save_figure

from ._domains import SHAPE

NAME = "lwr_local_global"
DESCRIPTION = "Fig. 2: LWR with many local lines, fewer local polynomials, one global polynomial"

# (K basis functions, degree of the local polynomials), from local to global
CONFIGS = ((16, 1), (8, 2), (4, 4), (2, 7), (1, 9))


def run(
    out_dir: Path,
    shape: Annotated[str, SHAPE] = "Snake",
    T: Annotated[int, Range(50, 5000)] = 400,
    overlap: Annotated[float, Range(0.01, 0.99)] = 0.3,
) -> dict[str, Any]:
    """Fit x2(t) of the first LASA demo (resampled to ``T`` samples) with LWR for each
    (K, degree) of ``CONFIGS``: fewer basis functions as the degree rises; RBFs evenly
    spread, ``overlap`` = value of an RBF at its neighbour's centre.

    Args:
        shape: LASA shape.
        T: samples of the demo.
        overlap: value of an RBF at its neighbour's centre.
    """
    d = oc.data.lasa(shape)[:1].resample(T)[0]
    t, y = d.t, d.x[:, 1]
    degree_global = CONFIGS[-1][1]
    rows = []
    for K, deg in CONFIGS:
        if K > 1:
            m = LWR(n_basis=K, degree=deg, overlap=overlap, ridge=0.0).fit(t, y)
        else:  # one RBF, whose rescaled weight is 1 everywhere: a global polynomial
            basis = RadialBasis(np.array([[0.5 * (t[0] + t[-1])]]), np.array([t[-1] - t[0]]), normalized=True)
            m = LWR(degree=deg, basis=basis, ridge=0.0).fit(t, y)
        rows.append((K, deg, m))
    tq = np.linspace(t[0], t[-1], 600)
    preds = [m.predict(tq) for _, _, m in rows]
    rmse = [float(np.sqrt(np.mean((m.predict(t) - y) ** 2))) for _, _, m in rows]
    poly = np.polynomial.Polynomial.fit(t, y, degree_global)  # independent: scaled-domain least squares
    err_poly = float(np.max(np.abs(preds[-1] - poly(tq))))

    fig, axes = plt.subplots(len(rows), 2, figsize=(13, 2.6 * len(rows)), gridspec_kw={"width_ratios": [1, 2.2]}, sharex=True)
    for r, ((K, deg, m), p, e) in enumerate(zip(rows, preds, rmse)):
        W = m._blend_weights(tq[:, None])  # (K, N) rescaled weights (eq. 8)
        local = m.local_predictions(tq)[:, :, 0]
        colors = plt.cm.viridis(np.linspace(0, 0.9, K))
        ax = axes[r, 0]
        for k in range(K):
            ax.plot(tq, W[k], color=colors[k], lw=1.3)
        ax.set_ylim(-0.05, 1.1)
        ax.set_ylabel(r"$\phi_k(t)$")
        ax.set_title(f"K = {K} basis functions", fontsize=9)
        ax = axes[r, 1]
        ax.plot(t, y, color="0.6", lw=4, alpha=0.6, label="demonstration")
        for k in range(K):
            show = W[k] > 0.1 if K > 1 else np.ones_like(tq, bool)
            ax.plot(tq[show], local[k, show], color=colors[k], lw=1.0, ls="--")
        ax.plot(tq, p, color="tab:red", lw=1.5, label="LWR (eq. 10)")
        ax.set_ylim(y.min() - 6, y.max() + 6)
        ax.set_ylabel("x2 [mm]")
        ax.set_title(f"local polynomials of degree {deg} (dashed, where $\\phi_k$ > 0.1); RMSE {e:.2f} mm", fontsize=9)
        if r == 0:
            ax.legend(fontsize=8, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("time t [s]")
    fig.suptitle(f"LWR on LASA {shape} (x2 of demo 1): from local lines (top) to a global polynomial (bottom)", fontsize=11)
    fig.tight_layout()
    save_figure(fig, out_dir / "lwr_local_global.png")
    out: dict[str, Any] = {f"rmse_K{K}_deg{deg}_mm": e for (K, deg, _), e in zip(rows, rmse)}
    out["max_rmse_mm"] = max(rmse)
    out["global_vs_polyfit_max_mm"] = err_poly
    out["n_parameters"] = [int(m.coef_.size) for _, _, m in rows]
    return out
