"""LASA demonstrations: positions, finite-difference velocities, and a figure with arrows."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import numpy as np

import occtrl as oc
from occtrl.viz.plots import plt, save_figure

from ._domains import N_LASA_DEMOS, SHAPE

NAME = "lasa_demos"
DESCRIPTION = "LASA handwriting demos with velocities by finite differences (figure with arrows)"


def run(
    out_dir: Path,
    shape: Annotated[str, SHAPE] = "Snake",
    n_demos: Annotated[int, N_LASA_DEMOS] = 7,
) -> dict[str, Any]:
    """Plot the first demos of a LASA shape with velocity arrows; compare our finite
    differences with the velocities shipped with the data.

    Args:
        shape: LASA shape.
        n_demos: number of demonstrations shown.
    """
    demos = oc.data.lasa(shape)[:n_demos]
    fd = [d.derivative(1, given=False) for d in demos]  # our finite differences
    given = [d.derivative(1) for d in demos]  # velocities shipped with the data set
    err = float(np.sqrt(np.mean(np.concatenate([(a - b) ** 2 for a, b in zip(fd, given)]))))
    speed = float(np.mean(np.concatenate([np.linalg.norm(v, axis=1) for v in given])))

    fig, ax = plt.subplots(figsize=(6, 5))
    for i, (d, v) in enumerate(zip(demos, fd)):
        ax.plot(d.x[:, 0], d.x[:, 1], lw=1.2, label=f"demo {i}")
        s = slice(0, None, 50)
        ax.quiver(d.x[s, 0], d.x[s, 1], v[s, 0], v[s, 1], angles="xy", scale_units="xy", scale=4.0, width=0.003, color="k", alpha=0.6)
    ax.plot(0, 0, "k*", ms=12, label="target")
    ax.set_xlabel("x1 [mm]")
    ax.set_ylabel("x2 [mm]")
    ax.set_title(f"LASA {shape}: {len(demos)} demos, velocity arrows (finite differences, 1/4 s)")
    ax.set_aspect("equal")
    ax.legend(fontsize=7, loc="best")
    save_figure(fig, out_dir / "demos.png")
    demos.save(out_dir / "demos.npz")
    return {
        "shape": shape,
        "n_demos": len(demos),
        "samples_per_demo": demos[0].T,
        "velocity_fd_rmse_mm_s": err,
        "mean_speed_mm_s": speed,
    }
