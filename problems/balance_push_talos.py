"""Push recovery on the physical plant: Talos stands in MuJoCo and takes torso pushes of
increasing impulse (``occtrl.sim.PushProtocol``: +x at the torso for 0.1 s after 0.5 s of
standing, 2.5 s to recover; 10, 20, ... N·s until a fall, then bisection to 1 N·s: the
protocol the Crocoddyl peer of ``scripts/bench_wbc.py`` is measured with).

Two controllers on the same whole-body inverse dynamics (:func:`occtrl.loops.standing_wbc`,
1 kHz, sole wrench cones, torque and joint limits hard), by default with the levels
``[CoM, centroidal angular momentum] > [torso orientation, posture]``:

- balance MPC + WBC (:class:`occtrl.loops.MPCBalance`): the LIPM plus flywheel (the upper
  body's angular momentum as a bounded reserve: the centroidal moment pivot may leave the
  support polygon), CoP in the polygon of the plant's soles, capture constraint, 1.6 s
  horizon in 40 intervals, replanned at 100 Hz from the measured CoM, momentum and torso
  angle; its CoM and momentum references go to the WBC;
- the baseline (:class:`occtrl.loops.ComPDBalance`): a fixed-gain CoM PD at the standing
  CoM, the momentum damped to zero.

``top_level=torso`` gives both the torso orientation at the top level instead (then the MPC
plans on the LIPM).

A push is recovered when the robot does not fall and its torso ends the trial within
``upright_tilt`` (0.3 rad) of upright: with the momentum top level, the baseline's CoM PD,
asked for more than the ankles give, folds the robot at the hips and stays folded (standing,
not recovered), where the MPC's plan bends the upper body and brings it back.
``max_impulse_Ns`` / ``max_impulse_baseline_Ns`` use that criterion;
``max_impulse_no_fall_Ns`` / ``max_impulse_baseline_no_fall_Ns`` count every trial that did
not fall (the fall detector's criterion, the one the Crocoddyl peer is measured with), and
the torso tilt at the end of every standing trial is in the metrics.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any

import numpy as np

import occtrl as oc
from occtrl.loops import ComPDBalance, MPCBalance, centroidal_path, sole_polygon
from occtrl.options import Choices, Range
from occtrl.progress import stage
from occtrl.sim import MujocoPlant, PushProtocol, Trajectory
from occtrl.sim import run as run_plant
from occtrl.viz.plots import plt, save_figure

#: the MPC interval (s): 40 intervals over the 1.6 s horizon; the flywheel's settings: MPCBalance's defaults
MPC_DT = 0.04
FLYWHEEL: dict[str, Any] = {}

#: recovered = not fallen and the torso back within 0.3 rad (17 deg) of upright at the end of the trial
UPRIGHT_TILT = 0.3

NAME = "balance_push_talos"
DESCRIPTION = "Talos on MuJoCo, torso pushes of increasing impulse: balance MPC (LIPM + flywheel, CoP polygon, capture point) + whole-body QP vs a CoM PD"


def _trials(plant: MujocoPlant, protocol: PushProtocol, make: Callable[[], Any], label: str) -> dict[str, Any]:
    """Push trials of one controller: the protocol's search for the largest recovered impulse
    (no fall and upright at the end), then the same search counting every trial that did not
    fall (the runs are deterministic: an impulse tried by both is run once)."""
    runs: dict[float, tuple[Trajectory, Any]] = {}

    def trial(impulse: float) -> Trajectory:
        if impulse not in runs:
            ctrl = make()
            tr = protocol.trial(plant, ctrl, impulse, record_every=10)
            runs[impulse] = (tr, ctrl)
            how = "fell (" + tr.fall_reason + ")" if tr.fell else f"stood, torso tilt {protocol.final_tilt(plant, tr):.2f} rad"
            stage(f"{label}: {impulse:.2f} N·s {how}, realtime factor {tr.realtime_factor:.2f}")
        return runs[impulse][0]

    best, trials = protocol.largest_recovered(lambda J: protocol.recovered(plant, trial(J)))
    best_no_fall, trials_no_fall = protocol.largest_recovered(lambda J: not trial(J).fell)
    return {"best": best, "trials": trials, "best_no_fall": best_no_fall, "trials_no_fall": trials_no_fall, "runs": runs}


def _physics(result: dict[str, Any]) -> dict[str, float]:
    """Physical checks over every trial: torques asked of the plant (over the limits), sole
    normal forces measured in MuJoCo and planned by the WBC."""
    runs = result["runs"].values()
    return {"torque_ratio_max": max(c.report()["torque_ratio_max"] for _, c in runs),
            "min_normal_force_N": min(float(tr.contact_forces[..., 2].min()) for tr, _ in runs),
            "wbc_min_normal_force_N": min(c.report()["wbc_min_normal_force_N"] for _, c in runs)}  # fmt: skip


def run(
    out_dir: Path,
    step: Annotated[float, Range(0.5, 100.0)] = 10.0,
    resolution: Annotated[float, Range(0.1, 50.0)] = 1.0,
    max_impulse: Annotated[float, Range(1.0, 500.0)] = 300.0,
    observe: Annotated[float, Range(0.3, 10.0)] = 2.5,
    horizon: Annotated[float, Range(0.2, 5.0)] = 1.6,
    mpc_dt: Annotated[float, Range(0.005, 0.2)] = MPC_DT,
    replan: Annotated[float, Range(0.001, 0.1)] = 0.01,
    mpc_stiffness: Annotated[float, Range(0.0, 1e4)] = 100.0,
    baseline_stiffness: Annotated[float, Range(0.0, 1e4)] = 100.0,
    top_level: Annotated[str, Choices(("momentum", "torso"), what="top level")] = "momentum",
    momentum_damping: Annotated[float, Range(0.0, 100.0)] = 5.0,
    flywheel: bool = True,
    upright_tilt: Annotated[float, Range(0.05, 3.14)] = UPRIGHT_TILT,
    standing: Annotated[float, Range(0.1, 60.0)] = 5.0,
    html: bool = True,
) -> dict[str, Any]:
    """Largest torso push recovered by the balance MPC + WBC and by the CoM-PD baseline.

    Args:
        step: impulse increment of the search (N·s).
        resolution: final bisection width (N·s).
        max_impulse: largest impulse tried (N·s).
        observe: seconds after a push to recover in.
        horizon: MPC horizon (s).
        mpc_dt: MPC interval (s).
        replan: seconds between MPC steps (0.01: 100 Hz).
        mpc_stiffness: CoM task stiffness about the MPC plan (1/s², critical damping).
        baseline_stiffness: CoM task stiffness of the PD baseline (1/s², critical damping).
        top_level: the WBC's top level beside the CoM, for both controllers: the centroidal
            angular momentum ("momentum") or the torso orientation ("torso").
        momentum_damping: the momentum task's rate (1/s), both controllers.
        flywheel: the MPC plans on the LIPM plus flywheel (with top_level=momentum), else the LIPM.
        upright_tilt: a push is recovered when the robot does not fall and its torso ends
            within this tilt (rad) of standing upright.
        standing: seconds of unpushed standing (MPC + WBC) for the drift.
        html: write the Meshcat replay of the MPC's largest recovered push.
    """
    plant = MujocoPlant("talos")
    protocol = PushProtocol(step=step, resolution=resolution, max_impulse=max_impulse, observe=observe, upright_tilt=upright_tilt)
    kd = None if top_level == "torso" else momentum_damping
    fly = dict(flywheel=True, **FLYWHEEL) if flywheel and kd is not None else {}

    def make_mpc() -> MPCBalance:
        return MPCBalance(plant, mpc_stiffness, replan=replan, momentum_damping=kd, horizon=horizon, dt=mpc_dt, **fly)

    def make_pd() -> ComPDBalance:
        return ComPDBalance(plant, baseline_stiffness, momentum_damping=kd)

    stage(f"1/4 balance MPC + WBC under {protocol}")
    mpc = _trials(plant, protocol, make_mpc, "MPC + WBC")
    stage("2/4 baseline: the same WBC with a fixed-gain CoM PD")
    base = _trials(plant, protocol, make_pd, "CoM PD + WBC")

    stage(f"3/4 standing {standing:g} s unpushed (MPC + WBC)")
    plant.reset()
    c0 = plant.com()
    still = run_plant(plant, make_mpc(), standing, record_every=10)
    drift = float(np.linalg.norm((plant.com() - c0)[:2]))

    stage("4/4 figure and replay")
    shown = mpc["best"] if mpc["best"] > 0 else min(mpc["runs"])
    if shown not in base["runs"]:  # the baseline at the impulse the figure shows
        ctrl = make_pd()
        base["runs"][shown] = (protocol.trial(plant, ctrl, shown, record_every=10), ctrl)
    save_figure(_figure(plant, protocol, shown, mpc, base), out_dir / "balance_push.png")
    tr_mpc, ctrl_mpc = mpc["runs"][shown]
    tr_mpc.save(out_dir / "trajectory.npz")
    if html:
        with oc.viz.MeshcatViewer(plant.robot) as viewer:
            viewer.save_html(out_dir / "balance_push.html", *tr_mpc.frames(), com=True)
    return _metrics(plant, mpc, base, drift, still.fell, shown, ctrl_mpc.report(), protocol)


def _final_tilt(plant: MujocoPlant, protocol: PushProtocol, result: dict[str, Any]) -> dict[str, float]:
    """Torso tilt from upright (rad) at the end of every trial that did not fall: how the
    push was taken (standing up again, or folded at the hips)."""
    return {f"{J:g}": protocol.final_tilt(plant, tr) for J, (tr, _) in sorted(result["runs"].items()) if not tr.fell}


def _metrics(plant: MujocoPlant, mpc: dict[str, Any], base: dict[str, Any], drift: float, standing_fell: bool, shown: float,
             report: dict[str, Any], protocol: PushProtocol) -> dict[str, Any]:  # fmt: skip
    """metrics.json: the interface keys first, then what explains them."""
    rtf = [tr.realtime_factor for tr, _ in mpc["runs"].values()]
    return {
        "max_impulse_Ns": mpc["best"],
        "max_impulse_baseline_Ns": base["best"],
        "standing_drift_m": drift,
        "realtime_factor": float(np.median(rtf)),
        "max_impulse_no_fall_Ns": mpc["best_no_fall"],
        "max_impulse_baseline_no_fall_Ns": base["best_no_fall"],
        "upright_tilt_rad": protocol.upright_tilt,
        "standing_fell": standing_fell,
        "trials_mpc": mpc["trials"],
        "trials_baseline": base["trials"],
        "trials_no_fall_mpc": mpc["trials_no_fall"],
        "trials_no_fall_baseline": base["trials_no_fall"],
        "falls_mpc": {f"{J:g}": tr.fall_reason for J, (tr, _) in mpc["runs"].items() if tr.fell},
        "falls_baseline": {f"{J:g}": tr.fall_reason for J, (tr, _) in base["runs"].items() if tr.fell},
        "final_torso_tilt_rad_mpc": _final_tilt(plant, protocol, mpc),
        "final_torso_tilt_rad_baseline": _final_tilt(plant, protocol, base),
        "physics_mpc": _physics(mpc),
        "physics_baseline": _physics(base),
        "shown_impulse_Ns": shown,
        "shown_mpc": report,
        "mpc_step_ms_median": report["mpc_step_ms_median"],
        "protocol": {"frame": protocol.frame, "direction": list(protocol.direction), "duration_s": protocol.duration,
                     "settle_s": protocol.settle, "observe_s": protocol.observe, "step_Ns": protocol.step,
                     "resolution_Ns": protocol.resolution},
    }  # fmt: skip


def _figure(plant: MujocoPlant, protocol: PushProtocol, impulse: float, mpc: dict[str, Any], base: dict[str, Any]) -> Any:
    """Top view and sagittal time series of CoM, capture point and CoP against the support
    polygon for one push under both controllers, and recovered vs impulse."""
    poly = sole_polygon(plant)
    omega = np.sqrt(9.81 / plant.robot.com(plant.q0)[2])
    fig, axes = plt.subplots(1, 3, figsize=(17, 4.8), gridspec_kw={"width_ratios": [1.0, 1.6, 1.1]})
    V = np.vstack([poly.vertices, poly.vertices[:1]])
    axes[0].plot(V[:, 1], V[:, 0], "k-", lw=1.2, label="support polygon")
    for s in plant.plant_model.soles:
        c = plant.robot.frame_placement(plant.q0, s.frame).act(np.array([*s.center[:2], 0.0]))
        hx, hy = s.half_size
        axes[0].add_patch(plt.Rectangle((c[1] - hy, c[0] - hx), 2 * hy, 2 * hx, fc="0.9", ec="0.6", zorder=0))
    t0, t1 = protocol.settle, protocol.settle + protocol.duration
    for (name, res), color in ((("MPC + WBC", mpc), "tab:blue"), (("CoM PD + WBC", base), "tab:red")):
        tr, _ = res["runs"][impulse]
        com, vcom, cop = centroidal_path(plant, tr)
        xi = com[:, 0] + vcom[:, 0] / omega
        end = " (fell)" if tr.fell else ""
        axes[0].plot(com[:, 1], com[:, 0], color=color, lw=2, label=f"{name}: CoM{end}")
        axes[0].plot(cop[:, 1], cop[:, 0], ".", color=color, ms=2, alpha=0.5, label=f"{name}: CoP (measured)")
        axes[1].plot(tr.t, com[:, 0], color=color, lw=2, label=f"{name}: CoM x{end}")
        axes[1].plot(tr.t, xi, "--", color=color, lw=1, label=f"{name}: capture point x")
        axes[1].plot(tr.t, cop[:, 0], ":", color=color, lw=1, label=f"{name}: CoP x (measured)")
    log = mpc["runs"][impulse][1].log
    axes[1].step([r[0] for r in log], [r[3][0] for r in log], where="post", color="tab:cyan", lw=0.8, label="MPC: planned CoP x")
    if any(not np.allclose(r[7], r[3]) for r in log):
        axes[1].step([r[0] for r in log], [r[7][0] for r in log], where="post", color="tab:purple", lw=0.8, label="MPC: planned CMP x")
    for x in (poly.vertices[:, 0].min(), poly.vertices[:, 0].max()):
        axes[1].axhline(x, color="k", lw=0.8)
    axes[1].axvspan(t0, t1, color="orange", alpha=0.25, label="push")
    axes[1].set_ylim(poly.vertices[:, 0].min() - 0.05, poly.vertices[:, 0].max() + 0.25)
    axes[0].set_xlabel("y [m]")
    axes[0].set_ylabel("x [m] (push direction)")
    axes[0].invert_xaxis()
    axes[0].set_aspect("equal", "datalim")
    axes[0].set_title(f"top view, {impulse:.1f} N·s torso push")
    axes[0].legend(fontsize=7, loc="lower left")
    axes[1].set_xlabel("time [s]")
    axes[1].set_ylabel("x [m]")
    axes[1].set_title("sagittal: CoM, capture point, CoP; black: polygon edges")
    axes[1].legend(fontsize=7, ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.13))
    for (name, res), color in ((("MPC + WBC", mpc), "tab:blue"), (("CoM PD + WBC", base), "tab:red")):
        J = np.array(sorted(res["runs"]))
        fell = np.array([res["runs"][j][0].fell for j in J], dtype=bool)
        tilt = np.array([np.nan if f else protocol.final_tilt(plant, res["runs"][j][0]) for j, f in zip(J, fell)])
        axes[2].plot(J[~fell], tilt[~fell], "o-", color=color, ms=4, label=f"{name}: stood (recovered up to {res['best']:.1f} N·s)")
        axes[2].plot(J[fell], np.full(fell.sum(), 2.0), "x", color=color, ms=7, label=f"{name}: fell")
        axes[2].axvline(res["best"], color=color, lw=0.8, ls="--")
    axes[2].axhline(protocol.upright_tilt, color="k", lw=0.8, ls=":", label=f"upright: tilt <= {protocol.upright_tilt:g} rad")
    axes[2].set_ylim(-0.05, 2.15)
    axes[2].set_xlabel("torso impulse [N·s]")
    axes[2].set_ylabel("torso tilt at the end [rad] (fell: 2)")
    axes[2].set_title("recovered = stood and upright, vs impulse")
    axes[2].legend(fontsize=7, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.13))
    fig.tight_layout()
    return fig
