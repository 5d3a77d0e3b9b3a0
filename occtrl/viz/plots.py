"""Matplotlib helpers shared by the problems' figures (non-interactive Agg backend)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402


def ellipse_points(mean: np.ndarray, cov: np.ndarray, n_std: float = 1.0, n_points: int = 64) -> np.ndarray:
    """Boundary of the ``n_std`` contour of a 2-D Gaussian, shape (n_points, 2)."""
    w, V = np.linalg.eigh(0.5 * (cov + cov.T))
    a = np.linspace(0.0, 2.0 * np.pi, n_points)
    circle = np.stack([np.cos(a), np.sin(a)], axis=1)
    return np.asarray(mean)[None] + n_std * (circle * np.sqrt(np.maximum(w, 0.0))) @ V.T


def plot_gaussians(
    ax: Any,
    means: np.ndarray,
    covs: np.ndarray,
    color: Any = "tab:red",
    alpha: float = 0.3,
    n_std: float = 1.0,
    dims: tuple[int, int] = (0, 1),
    label: str | None = None,
) -> None:
    """Draw filled covariance ellipses of K Gaussians (means (K, D), covs (K, D, D)) on ``ax``."""
    i, j = dims
    for k in range(len(means)):
        m = np.asarray(means[k])[[i, j]]
        c = np.asarray(covs[k])[np.ix_([i, j], [i, j])]
        pts = ellipse_points(m, c, n_std)
        ax.add_patch(Polygon(pts, closed=True, facecolor=color, edgecolor=color, alpha=alpha, label=label if k == 0 else None))
        ax.plot(*m, ".", color=color, ms=4)


def save_figure(fig: Any, path: str | Path, dpi: int = 120) -> Path:
    """Save and close a figure; returns the path."""
    path = Path(path)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return path





def plot_ilc_dmp(t: np.ndarray, nominal: np.ndarray, paths: list[np.ndarray], rms: list[float],
                 coupling: np.ndarray) -> Any:
    """Figure of an ILC-modulated DMP: 2-D paths of the trials against the demonstrated one,
    RMS error per trial, learned coupling term over time.

    Args:
        t: time (T,) s; nominal: demonstrated path (T, 2); paths: executed path per trial
            (T, 2) each; rms: RMS error per trial (same units as the paths); coupling (T, D).
    """
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    ax = axes[0]
    ax.plot(*nominal.T, "k--", lw=2, label="demonstrated")
    n = len(paths)
    for i in sorted({0, 1, n // 3, n - 1}):
        ax.plot(*paths[i].T, color=plt.cm.viridis(i / max(n - 1, 1)), label=f"trial {i}")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_aspect("equal", "datalim")
    ax.legend(fontsize=8)
    ax.set_title("executed paths under an unknown repeating force")
    ax = axes[1]
    ax.semilogy(range(n), rms, "o-")
    ax.set_xlabel("trial")
    ax.set_ylabel("RMS error")
    ax.set_title(f"{rms[0] / rms[-1]:.1f}x lower after {n - 1} trials")
    ax.grid(alpha=0.3, which="both")
    ax = axes[2]
    for d in range(coupling.shape[1]):
        ax.plot(t, coupling[:, d], label=f"c_{d}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("coupling term c(t) [x units]")
    ax.set_title("learned DMP coupling")
    ax.legend(fontsize=8)
    return fig
__all__ = ["ellipse_points", "plot_gaussians", "plot_ilc_dmp", "plt", "save_figure"]
