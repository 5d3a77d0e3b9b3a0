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


def plot_band(
    ax: Any,
    x: np.ndarray,
    mean: np.ndarray,
    std: np.ndarray,
    color: Any = "tab:blue",
    alpha: float = 0.25,
    n_std: float = 1.0,
    label: str | None = None,
    lw: float = 1.8,
) -> None:
    """A 1-D regression curve ``mean`` (N,) over ``x`` (N,) with a shaded ``n_std`` band
    (``std`` (N,), standard deviations, same units as ``mean``)."""
    x, mean, std = np.asarray(x), np.asarray(mean), np.asarray(std)
    ax.fill_between(x, mean - n_std * std, mean + n_std * std, color=color, alpha=alpha, lw=0)
    ax.plot(x, mean, color=color, lw=lw, label=label)


def plot_matrix(ax: Any, M: Any, title: str | None = None) -> None:
    """A matrix as blocks with gray levels proportional to ``|M|`` (white = exact zero), as the
    chapter draws operators and covariances (Fig. 9)."""
    A = np.abs(np.asarray(M.toarray() if hasattr(M, "toarray") else M, dtype=float))
    ax.imshow(A / max(A.max(), 1e-300), cmap="Greys", vmin=0.0, vmax=1.0, interpolation="nearest")
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title, fontsize=9)


def save_figure(fig: Any, path: str | Path, dpi: int = 120) -> Path:
    """Save and close a figure; returns the path."""
    path = Path(path)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return path


__all__ = ["ellipse_points", "plot_band", "plot_gaussians", "plot_matrix", "plt", "save_figure"]
