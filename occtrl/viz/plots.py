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


def plot_closed_loop(
    x: np.ndarray,
    u: np.ndarray,
    mu: np.ndarray,
    active: np.ndarray | None = None,
    dt: float | None = None,
    dims: tuple[int, int] = (0, 1),
    u_min: Any = None,
    u_max: Any = None,
    solve_time: np.ndarray | None = None,
    events: dict[str, int] | None = None,
    title: str | None = None,
) -> Any:
    """Figure of a closed-loop run: path in the plane ``dims``, positions and commands over
    time (with bounds), and the solve time per step.

    Args:
        x: states (S+1, n); u: commands (S, m); mu: reference targets (T, n).
        active: steps (T,) where the reference has non-zero precision (targets drawn there).
        dt: time step in seconds (x-axis in seconds), None for steps.
        u_min, u_max: command bounds drawn as dashed lines (scalars or (m,)).
        solve_time: controller time per step in seconds (S,), shown in ms.
        events: ``{label: step}`` marked by vertical lines (e.g. ``{"push": 80}``).
    """
    x, u, mu = np.asarray(x), np.asarray(u), np.asarray(mu)
    S = u.shape[0]
    scale = 1.0 if dt is None else float(dt)
    tx = np.arange(S + 1) * scale
    idx = np.minimum(np.arange(S + 1), mu.shape[0] - 1)
    act = np.ones(mu.shape[0], bool) if active is None else np.asarray(active, bool)
    ncol = 4 if solve_time is not None else 3
    fig, axes = plt.subplots(1, ncol, figsize=(4.2 * ncol, 3.6))
    i, j = dims
    ax = axes[0]
    ax.plot(mu[act, i], mu[act, j], ".", color="tab:red", ms=3, label="reference")
    ax.plot(x[:, i], x[:, j], color="k", lw=1.2, label="closed loop")
    ax.plot(*x[0, [i, j]], "o", color="k", ms=4)
    ax.set_xlabel(f"x{i}"), ax.set_ylabel(f"x{j}"), ax.axis("equal"), ax.legend(fontsize=7)
    ax = axes[1]
    for d, c in ((i, "tab:blue"), (j, "tab:green")):
        ax.plot(tx, x[:, d], color=c, lw=1.2, label=f"x{d}")
        ref_d = np.where(act[idx], mu[idx, d], np.nan)
        ax.plot(tx, ref_d, "--", color=c, lw=0.8)
    ax.set_xlabel("t [s]" if dt else "step"), ax.legend(fontsize=7)
    ax = axes[2]
    for k in range(u.shape[1]):
        ax.step(tx[:-1], u[:, k], where="post", lw=1.0, label=f"u{k}")
    for b in (u_min, u_max):
        if b is not None:
            for val in np.unique(np.atleast_1d(b)):
                if np.isfinite(val):
                    ax.axhline(val, color="gray", ls="--", lw=0.8)
    ax.set_xlabel("t [s]" if dt else "step"), ax.legend(fontsize=7)
    if solve_time is not None:
        ax = axes[3]
        ax.plot(tx[:-1], 1e3 * np.asarray(solve_time), lw=0.8, color="tab:purple")
        ax.set_ylabel("solve time [ms]"), ax.set_xlabel("t [s]" if dt else "step")
    for label, step in (events or {}).items():
        for ax in axes[1:]:
            ax.axvline(step * scale, color="tab:orange", lw=0.8)
        axes[1].text(step * scale, axes[1].get_ylim()[1], label, fontsize=7, color="tab:orange", va="top")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


__all__ = ["ellipse_points", "plot_closed_loop", "plot_gaussians", "plt", "save_figure"]
