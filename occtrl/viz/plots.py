"""Matplotlib figures of the library's objects: Gaussians and regression bands, HSMM states,
activations, durations and step-wise references (the chapter's Fig. 12-13), matrices, and
closed-loop runs.

The backend is matplotlib's (``MPLBACKEND`` or its default); ``occtrl run`` selects Agg
unless told otherwise, since it only writes files.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import FancyArrowPatch, Polygon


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


def state_colors(K: int) -> np.ndarray:
    """One distinct RGBA color per state, shape (K, 4) (the same state, the same color in
    every panel)."""
    cmap = plt.get_cmap("tab10" if K <= 10 else "tab20")
    return np.array([cmap(k % cmap.N) for k in range(K)])


def _positions(d: Any) -> np.ndarray:
    return np.asarray(d.x if hasattr(d, "x") else d)


def plot_hsmm_lqt(
    ax: Any,
    demos: Any,
    model: Any,
    reproductions: Any = (),
    dims: tuple[int, int] = (0, 1),
    n_std: float = 1.0,
    colors: np.ndarray | None = None,
    units: str = "mm",
) -> None:
    """Fig. 12 (top-left): demonstrations (gray), the model's states as ellipses (a color
    per state) and reproductions (red) with their starting points.

    Args:
        ax: matplotlib axes.
        demos: demonstrations, each (T_m, D) positions or with an ``.x`` attribute (a Demo).
        model: anything with ``means_`` (K, n) and ``full_covariances_`` (K, n, n) (an
            HSMM, HMM or GMM); ``dims`` index into n.
        reproductions: trajectories (T, >= 2) (e.g. LQT states ``[x, dx]``).
        n_std: ellipse size in standard deviations.
        units: axis units of the positions.
    """
    covs = model.full_covariances_
    K = len(model.means_)
    colors = state_colors(K) if colors is None else colors
    i, j = dims
    for m, d in enumerate(demos):
        x = _positions(d)
        ax.plot(x[:, i], x[:, j], color="0.6", lw=1.2, label="demonstrations" if m == 0 else None)
    for k in range(K):
        plot_gaussians(ax, model.means_[k : k + 1], covs[k : k + 1], color=colors[k], alpha=0.45, n_std=n_std, dims=dims)
    for m, x in enumerate(reproductions):
        x = np.asarray(x)
        ax.plot(x[:, i], x[:, j], color="tab:red", lw=1.6, label="reproductions (LQT)" if m == 0 else None)
        ax.plot(x[0, i], x[0, j], "o", color="tab:red", ms=4)
    ax.set_xlabel(f"x{i + 1} [{units}]")
    ax.set_ylabel(f"x{j + 1} [{units}]")
    ax.set_aspect("equal")


def plot_activation(ax: Any, t: np.ndarray, activation: np.ndarray, colors: np.ndarray | None = None) -> None:
    """State activation timeline (Fig. 12, bottom): ``activation`` (T, K) over ``t`` (T,) in s."""
    K = activation.shape[1]
    colors = state_colors(K) if colors is None else colors
    for k in range(K):
        ax.fill_between(t, 0.0, activation[:, k], color=colors[k], alpha=0.35, lw=0)
        ax.plot(t, activation[:, k], color=colors[k], lw=1.3)
    ax.set_ylim(0.0, 1.05)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(r"activation $h_k$ [-]")


def plot_durations(ax: Any, pmf: np.ndarray, dt: float, colors: np.ndarray | None = None) -> None:
    """State duration distributions: ``pmf`` (K, D_max) over 1 .. D_max steps of ``dt`` s."""
    K, D = pmf.shape
    colors = state_colors(K) if colors is None else colors
    d = np.arange(1, D + 1) * dt
    for k in range(K):
        ax.plot(d, pmf[k] / dt, color=colors[k], lw=1.5)
    ax.set_xlabel("state duration [s]")
    ax.set_ylabel("probability density [1/s]")


def plot_transition_graph(ax: Any, transmat: np.ndarray, colors: np.ndarray | None = None, min_prob: float = 0.02) -> None:
    """States on a circle, an arrow for each transition of probability >= ``min_prob``
    (self-transitions omitted: an HSMM's stays are its durations)."""
    K = transmat.shape[0]
    colors = state_colors(K) if colors is None else colors
    a = np.pi / 2 - 2 * np.pi * np.arange(K) / K
    xy = np.column_stack([np.cos(a), np.sin(a)])
    for i in range(K):
        for j in range(K):
            if i != j and transmat[i, j] >= min_prob:
                ax.add_patch(FancyArrowPatch(xy[i], xy[j], arrowstyle="-|>", mutation_scale=12, shrinkA=14, shrinkB=14,
                                             connectionstyle="arc3,rad=0.15", color="0.3", lw=0.6 + 1.4 * transmat[i, j]))
    for k in range(K):
        ax.plot(*xy[k], "o", ms=20, color=colors[k], mec="k")
        ax.text(*xy[k], str(k + 1), ha="center", va="center", fontsize=9, weight="bold")
    ax.set_xlim(-1.4, 1.4)
    ax.set_ylim(-1.4, 1.4)
    ax.set_aspect("equal")
    ax.axis("off")


def plot_stepwise_reference(
    ax: Any,
    t: np.ndarray,
    mean: np.ndarray,
    std: np.ndarray,
    states: np.ndarray,
    colors: np.ndarray | None = None,
    n_std: float = 1.0,
) -> None:
    """Fig. 13: a step-wise reference (black segments) with shaded areas of ``n_std``
    standard deviations, colored by state.

    Args:
        t: time (T,) in s; mean, std: (T,) of one dimension; states: (T,) state indices.
    """
    states = np.asarray(states)
    K = int(states.max()) + 1
    colors = state_colors(K) if colors is None else colors
    cut = np.flatnonzero(np.diff(states)) + 1
    dt = t[1] - t[0] if len(t) > 1 else 1.0
    for a, b in zip(np.r_[0, cut], np.r_[cut, len(t)]):
        te = np.r_[t[a:b], t[b - 1] + dt]
        m, s = mean[a], std[a]
        ax.fill_between(te[[0, -1]], m - n_std * s, m + n_std * s, color=colors[states[a]], alpha=0.35, lw=0)
        ax.plot(te[[0, -1]], [m, m], color="k", lw=1.5)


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


__all__ = [
    "ellipse_points",
    "plot_activation",
    "plot_band",
    "plot_closed_loop",
    "plot_durations",
    "plot_gaussians",
    "plot_hsmm_lqt",
    "plot_matrix",
    "plot_stepwise_reference",
    "plot_transition_graph",
    "plt",
    "save_figure",
    "state_colors",
]
