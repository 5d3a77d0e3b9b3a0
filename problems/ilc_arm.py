"""Iterative learning control on a 2-link arm with unmodelled friction (section 4.3)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import numpy as np

from occtrl.options import Range
from occtrl.progress import Progress
from occtrl.refine.arm_tracking import ArmTracking
from occtrl.refine.ilc import ILC
from occtrl.refine.repetitive_control import RepetitiveController
from occtrl.viz.plots import plt, save_figure

NAME = "ilc_arm"
DESCRIPTION = "PD-type ILC and repetitive control on a simulated 2-link arm with unmodelled friction"


def run(
    out_dir: Path,
    trials: Annotated[int, Range(1, 200)] = 10,
    periods: Annotated[int, Range(1, 200)] = 10,
) -> dict[str, Any]:
    """PD-type ILC over trials, and repetitive control over periods, on a 2-link arm whose
    friction the controller does not model.

    Args:
        trials: ILC trials after the first.
        periods: periods of the repetitive-control run.
    """
    plant = ArmTracking()
    T = 500  # 1 s trials
    qd, vd, ad = plant.reference(T)
    # PD-type learning on the position error (gains in N m / rad and N m / rad per step)
    ilc = ILC(T, 2, gain_p=5.0, gain_d=1.0 / plant.dt, shift=1)
    rho = ilc.convergence_factor(plant.markov(qd.mean(axis=0)))
    rms, errs = [], []
    for _ in Progress(range(trials + 1), "ILC trials"):
        e = plant.run(qd, vd, ad, ilc.u)
        rms.append(float(np.sqrt(np.mean(e**2))))
        errs.append(e)
        ilc.update(e)

    # repetitive control: the same arm, a periodic task run without resets, and a periodic
    # torque disturbance on top of the friction
    per = 500
    rc_plant = ArmTracking(disturbance=lambda t: np.array([0.3 * np.sin(2 * np.pi * t), 0.2 * np.cos(4 * np.pi * t)]))
    qp, vp, ap = rc_plant.reference(per * periods)
    rc = RepetitiveController(per, 2, gain=5.0, gain_d=1.0 / rc_plant.dt, shift=1)

    def ff(k: int, e: np.ndarray) -> np.ndarray:
        return rc.command()

    def obs(k: int, e: np.ndarray) -> None:
        if k > 0:
            rc.observe(e)

    e_rc = rc_plant.run(qp, vp, ap, feedforward=ff, observe=obs)
    rc_rms = np.sqrt(np.mean(e_rc.reshape(periods, per, 2) ** 2, axis=(1, 2)))

    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    axes[0].semilogy(range(len(rms)), 1e3 * np.array(rms), "o-")
    axes[0].set_xlabel("trial")
    axes[0].set_ylabel("RMS joint error [mrad]")
    axes[0].set_title(f"ILC: {rms[0] / rms[-1]:.1f}x lower after {trials} trials")
    t = np.arange(T) * plant.dt
    for i in sorted({0, 1, 3, trials} & set(range(trials + 1))):
        axes[1].plot(t, 1e3 * errs[i][:, 1], label=f"trial {i}")
    axes[1].set_xlabel("time [s]")
    axes[1].set_ylabel("joint 2 error [mrad]")
    axes[1].legend(fontsize=8)
    axes[1].set_title("tracking error along the trial")
    axes[2].semilogy(range(1, periods + 1), 1e3 * rc_rms, "s-", color="tab:green")
    axes[2].set_xlabel("period")
    axes[2].set_ylabel("RMS joint error [mrad]")
    axes[2].set_title("repetitive control (no resets, periodic disturbance)")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    save_figure(fig, out_dir / "ilc.png")
    np.savez(out_dir / "ilc.npz", rms=np.array(rms), rc_rms=rc_rms, u=ilc.u)
    return {
        "ilc_rms_first_mrad": 1e3 * rms[0],
        "ilc_rms_last_mrad": 1e3 * rms[-1],
        "ilc_reduction": rms[0] / rms[-1],
        "ilc_monotone": bool(np.all(np.diff(rms) < 0)),
        "eq69_factor": rho,
        "rc_rms_first_period_mrad": 1e3 * float(rc_rms[0]),
        "rc_rms_last_period_mrad": 1e3 * float(rc_rms[-1]),
        "rc_reduction": float(rc_rms[0] / rc_rms[-1]),
    }
