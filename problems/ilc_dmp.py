"""ILC-modulated DMP (section 4.3, ref. [25]): a 2-D point mass tracking a DMP is pushed by
an unknown repeating force; a coupling term in the DMP, learned by ILC from the tracking
error of each trial, makes the executed path the demonstrated one."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from occtrl.models import DMP
from occtrl.refine.ilc_dmp import ILCDMP
from occtrl.viz.plots import plot_ilc_dmp, save_figure

NAME = "ilc_dmp"
DESCRIPTION = "ILC-modulated DMP: a coupling term learned by ILC cancels an unknown repeating force on a 2-D point mass"
OPTIONS = {"trials": int, "n_steps": int}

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


def run(out_dir: Path, trials: int = 10, n_steps: int = 200) -> dict[str, Any]:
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
    return {
        "rms_first_mm": 1e3 * rms[0],
        "rms_last_mm": 1e3 * rms[-1],
        "reduction": rms[0] / rms[-1],
        "monotone": bool(np.all(np.diff(rms) < 0)),
        "threshold_reduction": 10.0,
        "trials": trials,
    }
