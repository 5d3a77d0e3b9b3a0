"""ILC-modulated DMP (section 4.3, ref. [25]) on a 2-D point mass tracking a DMP.

1. Disturbance: an unknown repeating force pushes the mass; the coupling term, learned by ILC
   from the position error of each trial, makes the executed path the demonstrated one.
2. Wall (Gams et al.'s force coupling): a stiff wall at y = 0.3 m stops the demonstrated
   motion; over the demo's contact phase the coupling is learned from the contact-force
   error (desired: press with 2 N), so the primitive bends along the wall instead of pushing
   into it."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import numpy as np

from occtrl.models import DMP
from occtrl.options import Range
from occtrl.refine.ilc_dmp import ILCDMP
from occtrl.viz.plots import save_figure

from ._figures import plot_ilc_dmp, plot_ilc_dmp_wall

NAME = "ilc_dmp"
DESCRIPTION = "ILC-modulated DMP on a 2-D point mass: coupling learned from position error (unknown force) and from contact-force error (wall)"

TAU = 1.0


def demo(n_steps: int) -> tuple[np.ndarray, np.ndarray]:
    """A 2-D minimum-jerk-like reaching demo: time (T,) s and positions (T, 2) m."""
    t = np.linspace(0.0, TAU, n_steps)
    s = t / TAU
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    return t, np.column_stack([0.5 * mj, 0.3 * np.sin(np.pi * s) + 0.2 * mj])


def disturbance(t: float, y: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The force the controller does not know (N, for a 1 kg mass): a push in -x around
    t = 0.4 s, a sinusoidal force in y, and viscous drag 2 N s/m. Repeats every trial."""
    return np.array([-3.0 * np.exp(-(((t - 0.4) / 0.1) ** 2)), 4.0 * np.sin(2 * np.pi * t)]) - 2.0 * v


def track(xd: np.ndarray, vd: np.ndarray, dt: float, kp: float = 200.0, kd: float = 20.0) -> np.ndarray:
    """Executed positions (T, 2) of a 1 kg point mass under PD tracking of (xd, vd) (gains in
    N/m and N s/m) and the :func:`disturbance`, semi-implicit Euler with step ``dt`` s."""
    T = xd.shape[0]
    y = np.empty_like(xd)
    y[0], v = xd[0], vd[0].copy()
    for k in range(T - 1):
        a = kp * (xd[k] - y[k]) + kd * (vd[k] - v) + disturbance(k * dt, y[k], v)
        v = v + dt * a
        y[k + 1] = y[k] + dt * v
    return y


WALL_Y = 0.3  # m
WALL_FORCE = -2.0  # desired contact force on the mass along y (N): press lightly


def track_wall(xd: np.ndarray, vd: np.ndarray, dt: float, kp: float = 200.0, kd: float = 20.0,
               stiffness: float = 5000.0, damping: float = 50.0) -> tuple[np.ndarray, np.ndarray]:
    """Executed positions (T, 2) and wall force on y (T,) (N) of a 1 kg point mass under PD
    tracking, with a spring-damper wall (N/m, N s/m) above ``WALL_Y``."""
    T = xd.shape[0]
    y = np.empty_like(xd)
    f = np.zeros(T)
    y[0], v = xd[0], vd[0].copy()
    for k in range(T - 1):
        f[k] = -stiffness * (y[k, 1] - WALL_Y) - damping * v[1] if y[k, 1] > WALL_Y else 0.0
        a = kp * (xd[k] - y[k]) + kd * (vd[k] - v) + np.array([0.0, f[k]])
        v = v + dt * a
        y[k + 1] = y[k] + dt * v
    f[-1] = f[-2]
    return y, f


def run_wall(trials: int, n_steps: int) -> dict[str, Any]:
    """Force-coupled ILC-DMP against the wall: per trial the commanded and executed paths,
    the wall force, and the RMS force error over the demo's contact phase."""
    t, x = demo(n_steps)
    dt = TAU / (n_steps - 1)
    model = ILCDMP(DMP(n_basis=30).fit([(t, x)]), n_steps, gain_p=0.5, gain_d=3.0, shift=max(1, round(0.02 / dt)))
    contact = model.nominal().x[:, 1] > WALL_Y  # where the demonstration goes through the wall
    out: dict[str, list] = {"commanded": [], "executed": [], "force": [], "rms": []}
    for _ in range(trials + 1):
        r = model.rollout()
        y, f = track_wall(r.x, r.dx, dt)
        ef = np.where(contact, f - WALL_FORCE, 0.0)
        out["commanded"].append(r.x)
        out["executed"].append(y)
        out["force"].append(f)
        out["rms"].append(float(np.sqrt(np.mean(ef[contact] ** 2))))
        model.update(np.column_stack([np.zeros(n_steps), ef]))  # N of error -> coupling on y
    out["t"], out["contact"], out["nominal"] = t, contact, model.nominal().x
    return out


def run(
    out_dir: Path,
    trials: Annotated[int, Range(1, 200)] = 10,
    n_steps: Annotated[int, Range(20, 5000)] = 200,
) -> dict[str, Any]:
    """ILC-modulated DMP: coupling learned from the position error under an unknown force, and
    from the contact-force error against a wall.

    Args:
        trials: ILC trials after the first.
        n_steps: time steps of the movement.
    """
    t, x = demo(n_steps)
    dmp = DMP(n_basis=30).fit([(t, x)])
    dt = TAU / (n_steps - 1)
    # PD-type learning; the shift anticipates the lag of the DMP + PD + mass chain (~0.06 s)
    shift = max(1, round(0.06 / dt))
    model = ILCDMP(dmp, n_steps, gain_p=300.0, gain_d=3000.0, shift=shift)
    nominal = model.nominal().x
    rms, paths = [], []
    for _ in range(trials + 1):
        r = model.rollout()
        y = track(r.x, r.dx, dt)
        e = nominal - y
        rms.append(float(np.sqrt(np.mean(e**2))))
        paths.append(y)
        model.update(e)
    fig = plot_ilc_dmp(t, nominal, paths, rms, model.coupling)
    save_figure(fig, out_dir / "ilc_dmp.png")
    np.savez(out_dir / "ilc_dmp.npz", rms=np.array(rms), coupling=model.coupling, nominal=nominal, paths=np.array(paths))
    wall = run_wall(trials, n_steps)
    fig = plot_ilc_dmp_wall(wall["t"], wall["nominal"], wall["commanded"], wall["executed"], wall["force"],
                            wall["rms"], WALL_Y, WALL_FORCE, wall["contact"])
    save_figure(fig, out_dir / "ilc_dmp_wall.png")
    wr = wall["rms"]
    return {
        "wall_force_rms_first_N": wr[0],
        "wall_force_rms_last_N": wr[-1],
        "wall_reduction": wr[0] / wr[-1],
        "wall_monotone": bool(np.all(np.diff(wr) < 0)),
        "rms_first_mm": 1e3 * rms[0],
        "rms_last_mm": 1e3 * rms[-1],
        "reduction": rms[0] / rms[-1],
        "monotone": bool(np.all(np.diff(rms) < 0)),
        "trials": trials,
    }
