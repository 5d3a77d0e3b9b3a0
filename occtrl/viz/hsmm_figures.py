"""Figures of the HSMM + LQT pipeline (chapter Fig. 12 and 13)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .plots import plot_gaussians, plt


def state_colors(K: int) -> np.ndarray:
    """K distinct colours (tab10 / tab20), RGBA (K, 4)."""
    cmap = plt.get_cmap("tab10" if K <= 10 else "tab20")
    return np.array([cmap(k % cmap.N) for k in range(K)])


def plot_states_and_reproductions(
    ax: Any,
    demos: list[np.ndarray],
    means: np.ndarray,
    covariances: np.ndarray,
    reproductions: list[np.ndarray],
    dims: tuple[int, int] = (0, 1),
    units: str = "mm",
) -> None:
    """Demos (grey), state Gaussians (coloured ellipses, 1 sd), reproductions (red): Fig. 12 top-left.

    Args:
        demos: per demo positions (T_m, >= 2).
        means, covariances: state parameters (K, D), (K, D, D); ``dims`` selects the plane.
        reproductions: each (T, >= 2).
    """
    i, j = dims
    for d in demos:
        ax.plot(d[:, i], d[:, j], color="0.6", lw=1.0)
    colors = state_colors(len(means))
    for k in range(len(means)):
        plot_gaussians(ax, means[k : k + 1], covariances[k : k + 1], color=colors[k], alpha=0.35, dims=dims)
    for r in reproductions:
        ax.plot(r[:, i], r[:, j], color="tab:red", lw=1.3)
        ax.plot(r[0, i], r[0, j], "o", color="tab:red", ms=4)
    ax.set_xlabel(f"x1 [{units}]")
    ax.set_ylabel(f"x2 [{units}]")
    ax.set_aspect("equal", adjustable="datalim")


def plot_activation(ax: Any, activation: np.ndarray, dt: float | None = None) -> None:
    """State activation weights over time (T, K), stacked as in Fig. 12 (bottom)."""
    T, K = activation.shape
    t = np.arange(T) * (dt or 1.0)
    colors = state_colors(K)
    for k in range(K):
        ax.plot(t, activation[:, k], color=colors[k], lw=1.5, label=f"state {k + 1}")
    ax.set_xlabel("time [s]" if dt else "time step")
    ax.set_ylabel("activation h_k(t)")
    ax.set_ylim(-0.02, 1.02)


def plot_stepwise_reference(ax: Any, ref: Any, dim: int, reproductions: list[np.ndarray], demos: list[np.ndarray] | None = None, units: str = "mm") -> None:
    """Fig. 13: the step-wise targets with ±1 sd of the reference (shaded by state colour)
    along one dimension, and LQT reproductions over time."""
    T = ref.T
    t = np.arange(T) * (ref.dt or 1.0)
    sd = np.sqrt(ref.covariances()[:, dim, dim])
    colors = state_colors(int(ref.states.max()) + 1) if ref.states is not None else None
    if demos is not None:
        for d in demos:
            ax.plot(np.linspace(0, t[-1], len(d)), d[:, dim], color="0.6", lw=0.8)
    if colors is not None:
        for k in np.unique(ref.states):
            mask = ref.states == k
            ax.fill_between(t, ref.mu[:, dim] - sd, ref.mu[:, dim] + sd, where=mask, color=colors[k], alpha=0.3, step="mid")
    ax.step(t, ref.mu[:, dim], where="mid", color="k", lw=1.0, label="step-wise target")
    for r in reproductions:
        ax.plot(t[: len(r)], r[:, dim], color="tab:red", lw=1.2)
    ax.set_xlabel("time [s]" if ref.dt else "time step")
    ax.set_ylabel(f"x{dim + 1} [{units}]")
