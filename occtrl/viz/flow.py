"""Flow fields of 2-D dynamical systems, in the style of the chapter's Fig. 4: speed as a
colour map, streamlines or arrows for the direction, white energy level sets."""

from __future__ import annotations

from typing import Any

import numpy as np

from .plots import plt


def grid_2d(lo: np.ndarray, hi: np.ndarray, n: int = 60, margin: float = 0.1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A regular grid over the box ``[lo, hi]`` (2,) widened by ``margin`` of its size.

    Returns:
        ``(gx (n,), gy (n,), points (n * n, 2))`` with points in row-major order (y outer).
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    pad = margin * (hi - lo)
    gx = np.linspace(lo[0] - pad[0], hi[0] + pad[0], n)
    gy = np.linspace(lo[1] - pad[1], hi[1] + pad[1], n)
    X, Y = np.meshgrid(gx, gy)
    return gx, gy, np.column_stack([X.ravel(), Y.ravel()])


def plot_flow_field(
    ax: Any,
    gx: np.ndarray,
    gy: np.ndarray,
    velocity: np.ndarray,
    energy: np.ndarray | None = None,
    n_levels: int = 12,
    cmap: str = "viridis",
    stream: bool = True,
) -> None:
    """Draw a 2-D flow field on ``ax``.

    Args:
        gx, gy: grid axes, shapes (nx,), (ny,).
        velocity: velocities at the grid points, shape (ny * nx, 2) (row-major, y outer).
        energy: optional energy at the grid points (ny * nx,), drawn as white level sets
            (levels at quantiles of its square root, so that they spread over the plane).
        n_levels: number of energy levels.
        cmap: colour map of the speed (log scale).
        stream: streamlines (True) or arrows.
    """
    ny, nx = len(gy), len(gx)
    U = velocity[:, 0].reshape(ny, nx)
    V = velocity[:, 1].reshape(ny, nx)
    speed = np.hypot(U, V)
    ax.pcolormesh(gx, gy, np.log10(speed + 1e-6 * max(speed.max(), 1e-300)), cmap=cmap, shading="auto", alpha=0.85)
    if stream:
        ax.streamplot(gx, gy, U, V, color="k", density=1.0, linewidth=0.5, arrowsize=0.6)
    else:
        s = max(1, nx // 20)
        ax.quiver(gx[::s], gy[::s], (U / (speed + 1e-12))[::s, ::s], (V / (speed + 1e-12))[::s, ::s], color="k", width=0.002)
    if energy is not None:
        E = np.sqrt(np.maximum(np.asarray(energy, float).reshape(ny, nx), 0.0))
        levels = np.unique(np.quantile(E, np.linspace(0.02, 0.9, n_levels)))
        if levels.size > 1:
            ax.contour(gx, gy, E, levels=levels, colors="w", linewidths=0.7)
    ax.set_xlim(gx[0], gx[-1])
    ax.set_ylim(gy[0], gy[-1])
    ax.set_aspect("equal")


__all__ = ["grid_2d", "plot_flow_field", "plt"]
