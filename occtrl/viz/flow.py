"""Flow fields of 2-D dynamical systems, in the style of the chapter's Fig. 4: speed as a
colour map, streamlines or arrows for the direction, white energy level sets."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.colors import LogNorm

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


def speed(velocity: np.ndarray) -> np.ndarray:
    """Speed of velocities (N, 2), plus 1e-6 of the largest (a field that vanishes at its
    attractor stays finite on a log scale)."""
    s = np.hypot(velocity[:, 0], velocity[:, 1])
    return s + 1e-6 * max(float(s.max()), 1e-300)


def plot_flow_field(
    ax: Any,
    gx: np.ndarray,
    gy: np.ndarray,
    velocity: np.ndarray,
    energy: np.ndarray | None = None,
    n_levels: int = 12,
    cmap: str = "viridis",
    stream: bool = True,
    vmin: float | None = None,
    vmax: float | None = None,
) -> Any:
    """Draw a 2-D flow field on ``ax``.

    Args:
        gx, gy: grid axes, shapes (nx,), (ny,).
        velocity: velocities at the grid points, shape (ny * nx, 2) (row-major, y outer).
        energy: optional energy at the grid points (ny * nx,), drawn as white level sets
            (levels at quantiles of its square root, so that they spread over the plane).
        n_levels: number of energy levels.
        cmap: colour map of the speed (log scale, :func:`speed`).
        stream: streamlines (True) or arrows.
        vmin, vmax: colour range of the speed, in the units of ``velocity`` (None: this
            field's own range); give the same to several panels to share a colour bar.

    Returns:
        the speed's colour mesh (for ``fig.colorbar``, which then shows the speed on a
        log scale).
    """
    ny, nx = len(gy), len(gx)
    U = velocity[:, 0].reshape(ny, nx)
    V = velocity[:, 1].reshape(ny, nx)
    sp = speed(velocity).reshape(ny, nx)
    norm = LogNorm(vmin=sp.min() if vmin is None else vmin, vmax=sp.max() if vmax is None else vmax)
    mesh = ax.pcolormesh(gx, gy, sp, cmap=cmap, shading="auto", alpha=0.85, norm=norm)
    if stream:
        ax.streamplot(gx, gy, U, V, color="k", density=1.0, linewidth=0.5, arrowsize=0.6)
    else:
        s = max(1, nx // 20)
        ax.quiver(gx[::s], gy[::s], (U / sp)[::s, ::s], (V / sp)[::s, ::s], color="k", width=0.002)
    if energy is not None:
        E = np.sqrt(np.maximum(np.asarray(energy, float).reshape(ny, nx), 0.0))
        levels = np.unique(np.quantile(E, np.linspace(0.02, 0.9, n_levels)))
        if levels.size > 1:
            ax.contour(gx, gy, E, levels=levels, colors="w", linewidths=0.7)
    ax.set_xlim(gx[0], gx[-1])
    ax.set_ylim(gy[0], gy[-1])
    ax.set_aspect("equal")
    return mesh


__all__ = ["grid_2d", "plot_flow_field", "plt", "speed"]
