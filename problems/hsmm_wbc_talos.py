"""Learned impedance on a physical humanoid: the main job's Snake drawn by Talos's right hand
in MuJoCo, the LQT's gains as the hand's stiffness and damping, pushes on the hand.

Stages:
    1. demonstrations and model as in the main job: LASA Snake, HSMM on [x, dx];
    2. Reference: the HSMM's step-wise targets and full precisions; by default their
       position marginal (``precision="position"``: the hand's stiffness follows the learned
       position variance), or the full [x, dx] precisions (``precision="full"``);
    3. controller: recursive LQT on a 2-D double integrator; its time-varying gains
       ``K_t = [K_p, K_d]`` become the right hand's impedance in the vertical writing plane
       in front of the robot (:class:`occtrl.loops.LearnedImpedance`, chapter 4.1 and
       Fig. 12-13), its optimal commands the feed-forward;
    4. physics: Talos stands on MuJoCo (1 kHz, torque limits, box soles); the whole-body
       inverse dynamics [CoM, torso orientation] > [right hand] > [posture] runs at every
       step (:class:`occtrl.loops.PhysicalLoop`); the hand holds, approaches the start of the
       drawing (min-jerk, fixed stiffness), draws it with the learned impedance and holds;
    5. pushes: at the start of the inner HSMM segments, the same push on the hand along the
       directions of lowest and of highest learned position precision (largest and smallest
       variance), each from the unpushed run's state at that time (snapshots); the deviation
       from the unpushed run along the push and the return to it;
    6. outputs: a Fig. 12-style figure (pushed and unpushed hand paths over the HSMM
       states, deviations, learned stiffness), the unpushed trajectory.npz, pushes.npz, an
       HTML replay.

Metrics: ``hand_rms_mm`` (unpushed tracking of the LQT's plan while drawing),
``compliance_ratio`` (geometric mean over the phases of the deviation along the
lowest-precision direction over that along the highest, same push), ``falls`` (runs that
fell, pushed ones included), ``realtime_factor`` (the unpushed run: simulation, inverse
dynamics and policy, in simulated seconds per wall-clock second).
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import Annotated, Any

import numpy as np

import occtrl as oc
from occtrl.options import Choices, Range
from occtrl.progress import stage
from occtrl.viz.plots import plot_hsmm_lqt, plt, save_figure, state_colors

from ._domains import N_LASA_DEMOS, POSITIVE, SEED
from .hsmm_lqt_talos import PATH_SIZE

NAME = "hsmm_wbc_talos"
DESCRIPTION = "LASA Snake -> HSMM -> LQT gains as the hand's impedance -> whole-body inverse dynamics on MuJoCo Talos; hand pushes"

#: The writing plane: x1 -> -y (the robot's right), x2 -> +z, in front of the robot.
PLANE = np.array([[0.0, 0.0], [-1.0, 0.0], [0.0, 1.0]])


def _model(n_states: int, T: int, n_demos: int, seed: int, R: float, precision: str, time_scale: float) -> SimpleNamespace:
    """Stages 1-3: demonstrations (time scaled), HSMM, Reference, recursive LQT."""
    stage(f"1/5 LASA Snake, HSMM ({n_states} states), Reference ({precision} precision), recursive LQT")
    demos = oc.data.lasa("Snake")[:n_demos].resample(T)
    X = [x * np.r_[1.0, 1.0, 1.0 / time_scale, 1.0 / time_scale] for x in demos.features(order=1)]  # [mm, mm/s]
    dt = time_scale * float(np.mean([d.duration for d in demos])) / (T - 1)
    hsmm = oc.models.HSMM(n_states=n_states, duration="lognormal", random_state=seed).fit(X)
    ref = hsmm.reference(T=T, dt=dt)
    tracked = ref.select([0, 1]).embed(4, [0, 1]) if precision == "position" else ref
    system = oc.control.Integrator(dim=2, order=2, dt=dt)
    sol = oc.control.lqt(system, tracked, R=R, x0=np.mean([x[0] for x in X], axis=0), method="recursive")
    extent = np.ptp(np.vstack([x[:, :2] for x in X]), axis=0)
    return SimpleNamespace(X=X, dt=dt, hsmm=hsmm, ref=ref, sol=sol, extent=extent)


def _controller(plant: oc.sim.MujocoPlant, m: SimpleNamespace, normal_stiffness: float, approach: float, settle: float) -> SimpleNamespace:
    """The writing plane in front of Talos, the learned impedance, the phases of the hand's
    policy, and the inverse dynamics [CoM, torso orientation] > [right hand] > [posture]."""
    robot = plant.robot
    hand_start = robot.frame_placement(plant.q0, "right_hand").translation.copy()
    scale = PATH_SIZE / float(np.max(m.extent))
    centre = hand_start + np.array([0.25, 0.05, 0.30])  # the LASA target (the plan's end) sits here
    plane = oc.loops.TaskMap(centre - scale * PLANE @ m.sol.x[-1, :2], PLANE, scale)
    impedance = oc.loops.LearnedImpedance(m.sol, plane, normal_stiffness=normal_stiffness)
    stiff = {"stiffness": normal_stiffness}
    policy = oc.loops.PolicySequence([
        (0.0, oc.loops.TrajectoryPolicy(hand_start[None], 0.01, **stiff)),
        (settle, oc.loops.TrajectoryPolicy.min_jerk(hand_start, impedance.positions[0], approach, 0.01, **stiff)),
        (settle + approach, impedance),
    ])  # fmt: skip
    soles = [oc.inverse_dynamics.SoleContact.from_sole(s, friction=0.5) for s in plant.plant_model.soles]
    Acc = oc.inverse_dynamics.AccelerationTask
    hand = Acc(oc.ik.FrameTask(robot, "right_hand", mask="position"), stiffness=normal_stiffness)
    levels = [[Acc(oc.ik.ComTask(robot), stiffness=100.0), Acc(oc.ik.FrameTask(robot, "torso_2_link", mask="orientation"), stiffness=100.0)],
              [hand], [Acc(oc.ik.PostureTask(robot, plant.q0), stiffness=30.0)]]  # fmt: skip
    wbc = oc.inverse_dynamics.InverseDynamics(robot, soles, levels, joint_friction=False)
    return SimpleNamespace(plane=plane, impedance=impedance, policy=policy, loop=oc.loops.PhysicalLoop(plant, wbc, [hand]),
                           hand_start=hand_start, t_plan=settle + approach)  # fmt: skip


def push_phases(states: np.ndarray, n_phases: int, offset: int = 2) -> list[int]:
    """LQT steps of the pushes: ``offset`` steps into the inner segments of the state
    sequence (the first and last segments left out), ``n_phases`` of them spread evenly."""
    starts = np.flatnonzero(np.diff(states)) + 1  # starts of segments 1 .. K-1
    inner = starts[:-1] if len(starts) > 1 else starts
    pick = np.unique(np.round(np.linspace(0, len(inner) - 1, min(n_phases, len(inner)))).astype(int))
    return [int(inner[i]) + offset for i in pick]


def _direction(d: np.ndarray) -> np.ndarray:
    """An eigenvector with a fixed sign (its largest component positive)."""
    return d * np.sign(d[np.argmax(np.abs(d))])


def _pushes(c: SimpleNamespace, nominal: oc.loops.LoopRun, snapshots: list[oc.loops.LoopSnapshot], phases: list[int], impulse: float, push_duration: float,
            window: float) -> list[dict[str, Any]]:  # fmt: skip
    """Stage 5: from each phase's snapshot, the same push along the lowest- and the
    highest-precision direction; the response of each against the unpushed run."""
    trials = []
    robot = c.loop.plant.robot
    for j, snap in zip(phases, snapshots):
        low, high, prec = c.impedance.precision_directions(j)
        L = oc.loops.contact_inverse_inertia(robot, nominal.q[nominal.window(snap.t)[0]], "right_hand")
        for which, d in (("low", _direction(low)), ("high", _direction(high))):
            push = oc.sim.Push("right_hand", impulse * d, push_duration, snap.t)
            run, _ = c.loop.run(c.policy, window, pushes=[push], start=snap)
            r = oc.loops.push_response(run, nominal, d, snap.t)
            trials.append({"phase_step": j, "direction": which, "precision": float(prec[0] if which == "low" else prec[1]), "t": snap.t,
                           "push": push, "run": run, "response": r, "inverse_inertia": float(d @ L @ d)})  # fmt: skip
            stage(f"   push at step {j} ({snap.t:.2f} s) along the {which}-precision direction: peak {1e3 * r.peak:.1f} mm, "
                  f"back within {r.fraction:.0%} after {r.return_time:.2f} s")  # fmt: skip
    return trials


def _ratio(trials: list[dict[str, Any]], key: str = "peak") -> tuple[float, list[float]]:
    """Per phase, the peak deviation along the lowest- over the highest-precision
    direction (``key="peak"``), or the hand's inverse inertia along them
    (``"inverse_inertia"``: how much of the ratio the body's inertia alone explains);
    their geometric mean."""
    by_phase: dict[int, dict[str, float]] = {}
    for tr in trials:
        by_phase.setdefault(tr["phase_step"], {})[tr["direction"]] = tr["response"].peak if key == "peak" else tr[key]
    ratios = [p["low"] / p["high"] for p in by_phase.values()]
    return float(np.exp(np.mean(np.log(ratios)))), ratios


def _figure(out_dir: Path, m: SimpleNamespace, c: SimpleNamespace, nominal: oc.loops.LoopRun, trials: list[dict[str, Any]], ratio: float) -> None:
    """Fig. 12-style: the drawing under physics over the HSMM states with the pushed runs;
    the deviation after each push; the learned stiffness along the two directions."""
    fig = plt.figure(figsize=(15, 8.5))
    gs = fig.add_gridspec(2, 2, width_ratios=[1.15, 1.0], hspace=0.35, wspace=0.22)
    ax = fig.add_subplot(gs[:, 0])
    plane = c.plane  # everything in the world's (y, z), front view
    A, o = plane.scale * plane.basis[1:], plane.origin[1:]
    states = SimpleNamespace(means_=m.hsmm.means_[:, :2] @ A.T + o, full_covariances_=A @ m.hsmm.full_covariances_[:, :2, :2] @ A.T)
    plot_hsmm_lqt(ax, [x[:, :2] @ A.T + o for x in m.X], states, units="m")
    plan = nominal.window(c.t_plan, c.t_plan + c.impedance.duration)
    ax.plot(*c.impedance.positions[:, 1:].T, "k--", lw=1.2, label="LQT plan")
    ax.plot(*nominal.positions[plan, 1:].T, color="tab:red", lw=1.6, label="right hand, unpushed (MuJoCo)")
    colors = {"low": "tab:blue", "high": "tab:green"}
    for i, tr in enumerate(trials):  # the excursion (pushed - unpushed at the same time), drawn from the push point
        run = tr["run"]
        rows = run.window(tr["t"])
        delta = run.positions[rows, 1:] - nominal.positions[np.searchsorted(nominal.t, run.t[rows] - 1e-9), 1:]
        p = run.positions[rows[0], 1:] + delta
        ax.plot(*p.T, color=colors[tr["direction"]], lw=1.2,
                label=f"excursion after a push along the {tr['direction']}est precision" if i < 2 else None)  # fmt: skip
        d = tr["push"].impulse[1:] / np.linalg.norm(tr["push"].impulse)
        ax.annotate("", xy=p[0] + 0.015 * d, xytext=p[0], arrowprops={"arrowstyle": "->", "color": colors[tr["direction"]], "lw": 1.5})
    ax.set_xlabel("y [m]")
    ax.set_ylabel("z [m]")
    ax.invert_xaxis()  # seen from the front of the robot
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=2)
    impulse = np.linalg.norm(trials[0]["push"].impulse) if trials else 0.0
    ax.set_title(f"the Snake drawn by Talos on MuJoCo (front view), HSMM states;\n"
                 f"pushes of {impulse:.2g} N·s on the hand (arrows), the hand's excursion from the unpushed run")  # fmt: skip
    ax = fig.add_subplot(gs[0, 1])
    cmap = plt.cm.viridis(np.linspace(0, 0.9, max(1, len(trials) // 2)))
    for i, tr in enumerate(trials):
        r, run = tr["response"], tr["run"]
        rows = run.window(tr["t"])
        j = np.searchsorted(nominal.t, run.t[rows] - 1e-9)
        dev = (run.positions[rows] - nominal.positions[j]) @ r.direction
        ax.plot(run.t[rows] - tr["t"], 1e3 * dev, color=cmap[i // 2], ls="-" if tr["direction"] == "low" else "--",
                label=f"step {tr['phase_step']}" if tr["direction"] == "low" else None)  # fmt: skip
    ax.set_xlabel("time after the push [s]")
    ax.set_ylabel("deviation along the push [mm]")
    ax.set_title(f"solid: lowest-precision direction, dashed: highest; compliance ratio {ratio:.2f}")
    ax.legend(fontsize=8, ncol=2)
    ax.grid(alpha=0.3)
    ax = fig.add_subplot(gs[1, 1])
    steps = np.arange(m.sol.T - 1)
    k = np.array([[d @ c.impedance.stiffness[s] @ d for d in c.impedance.precision_directions(s)[:2]] for s in steps])
    t = c.t_plan + steps * m.dt
    ax.plot(t, k[:, 0], color=colors["low"], label="along the lowest-precision direction")
    ax.plot(t, k[:, 1], color=colors["high"], label="along the highest-precision direction")
    seg = np.flatnonzero(np.diff(np.r_[-1, m.ref.states]))  # first step of each segment
    for s, col in zip(seg, state_colors(len(m.hsmm.means_))[m.ref.states[seg]]):
        ax.axvspan(c.t_plan + s * m.dt, c.t_plan + (s + 1) * m.dt, color=col, alpha=0.8)
    for tr in trials[::2]:
        ax.axvline(tr["t"], color="k", lw=0.6, ls=":")
    ax.set_xlabel("time [s] (coloured ticks: HSMM segment starts, dotted: pushes)")
    ax.set_ylabel(r"learned stiffness $d^T K_p d$ [1/s$^2$]")
    ax.set_title("the LQT's gains as the hand's stiffness")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    save_figure(fig, out_dir / "hsmm_wbc.png")


def _figure_tracking(out_dir: Path, c: SimpleNamespace, nominal: oc.loops.LoopRun) -> None:
    """The unpushed run: hand tracking error and the largest torque over its limit, in time."""
    tr = nominal.trajectory
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    axes[0].semilogy(nominal.t, np.maximum(1e3 * nominal.errors[:, 0], 1e-3), color="tab:red")
    for x, lab in ((c.t_plan, "drawing starts"), (c.t_plan + c.impedance.duration, "holds")):
        axes[0].axvline(x, color="k", ls="--", lw=0.8)
        axes[0].text(x, axes[0].get_ylim()[1], lab, fontsize=8, va="top")
    axes[0].set_ylabel("hand error to the reference [mm]")
    axes[0].grid(alpha=0.3, which="both")
    effort = c.loop.wbc.effort_limit
    on = effort > 0
    axes[1].plot(tr.t, np.abs(tr.extra["tau_commanded"][:, on] / effort[on]).max(axis=1), color="tab:purple")
    axes[1].axhline(1.0, color="k", ls=":", lw=0.8)
    axes[1].set_ylabel("max |τ| / effort limit")
    axes[1].set_xlabel("time [s]")
    axes[1].grid(alpha=0.3)
    fig.tight_layout()
    save_figure(fig, out_dir / "tracking.png")


def _save(out_dir: Path, nominal: oc.loops.LoopRun, trials: list[dict[str, Any]], html: bool, c: SimpleNamespace) -> None:
    """trajectory.npz (the unpushed run), pushes.npz (each pushed window), talos.html."""
    nominal.trajectory.save(out_dir / "trajectory.npz")
    arrays: dict[str, Any] = {}
    for i, tr in enumerate(trials):
        run = tr["run"]
        arrays.update({f"t_{i}": run.t, f"q_{i}": run.q, f"hand_{i}": run.positions, f"direction_{i}": tr["response"].direction,
                       f"impulse_{i}": tr["push"].impulse, f"start_{i}": tr["t"], f"tau_{i}": run.trajectory.tau,
                       f"tau_commanded_{i}": run.trajectory.extra["tau_commanded"], f"contact_forces_{i}": run.trajectory.contact_forces})  # fmt: skip
    np.savez_compressed(out_dir / "pushes.npz", **arrays)
    if html:
        with oc.viz.MeshcatViewer(c.loop.plant.robot, server=False) as viewer:
            viewer.draw_path("plan", c.impedance.positions)
            viewer.save_html(out_dir / "talos.html", *nominal.trajectory.frames(fps=25))


def _checks(c: SimpleNamespace, runs: list[Any]) -> dict[str, Any]:
    """What physics must hold in every run: torques within the limits as commanded (never
    clamped by the plant), soles pushing on the ground, the drawing level never relaxed."""
    effort = c.loop.wbc.effort_limit
    on = effort > 0
    tau = np.vstack([r.trajectory.extra["tau_commanded"] for r in runs])
    applied = np.vstack([r.trajectory.tau for r in runs])
    fz = np.concatenate([r.trajectory.contact_forces[:, :, 2].ravel() for r in runs])
    return {"torque_limit_ratio": float(np.abs(tau[:, on] / effort[on]).max()), "torques_clamped": bool(np.abs(tau - applied).max() > 0),
            "min_normal_force_N": float(fz.min()), "hand_level_relaxed_steps": int(sum(r.relaxed.sum() for r in runs)),
            "wbc_step_median_ms": 1e3 * float(np.nanmedian(np.concatenate([r.step_times for r in runs])))}  # fmt: skip


def run(
    out_dir: Path,
    n_states: Annotated[int, Range(2, 30)] = 7,
    T: Annotated[int, Range(20, 2000)] = 200,
    n_demos: Annotated[int, N_LASA_DEMOS] = 5,
    R: Annotated[float, POSITIVE] = 1e-4,
    precision: Annotated[str, Choices(("position", "full"), what="precision")] = "position",
    impulse: Annotated[float, Range(0, 20, open_lo=True)] = 1.0,
    push_duration: Annotated[float, Range(0.001, 1.0)] = 0.1,
    window: Annotated[float, Range(0.05, 10.0)] = 1.0,
    n_phases: Annotated[int, Range(0, 30)] = 5,
    approach: Annotated[float, Range(0.1, 10.0)] = 1.5,
    settle: Annotated[float, Range(0.0, 10.0)] = 0.3,
    hold: Annotated[float, Range(0.0, 10.0)] = 0.5,
    time_scale: Annotated[float, Range(0.05, 10.0)] = 1.0,
    normal_stiffness: Annotated[float, POSITIVE] = 100.0,
    html: bool = True,
    seed: Annotated[int, SEED] = 0,
) -> dict[str, Any]:
    """Learned impedance on MuJoCo Talos (see the module docstring for the stages).

    Args:
        n_states: HSMM states.
        T: steps of the demos and of the LQT.
        n_demos: number of LASA demonstrations used.
        R: LQT control weight (mm/s² units): sets the overall stiffness, K_p ~ (Q/R)^1/2.
        precision: tracking precision of the LQT: "position" (the position marginal) or "full" ([x, dx]).
        impulse: push on the hand, N·s.
        push_duration: seconds the push lasts.
        window: seconds simulated after each push.
        n_phases: phases pushed (starts of the inner HSMM segments, spread evenly).
        approach: seconds of the min-jerk approach to the start of the drawing.
        settle: seconds standing before the approach.
        hold: seconds holding the end of the drawing.
        time_scale: the drawing lasts time_scale times the demonstrations' duration.
        normal_stiffness: stiffness (1/s²) of the hand across the writing plane and during the approach.
        html: write the Meshcat replay talos.html.
        seed: random seed.
    """
    m = _model(n_states, T, n_demos, seed, R, precision, time_scale)
    plant = oc.sim.MujocoPlant("talos")
    c = _controller(plant, m, normal_stiffness, approach, settle)
    phases = push_phases(m.ref.states, n_phases)
    end = c.t_plan + c.impedance.duration
    stage(f"2/5 MuJoCo Talos, 1 kHz: stand {settle:g} s, approach {approach:g} s, draw {c.impedance.duration:.2f} s, hold {hold:g} s")
    nominal, snapshots = c.loop.run(c.policy, end + hold, snapshot_at=[c.t_plan + j * m.dt for j in phases], progress=True)
    stage(f"3/5 {len(snapshots)} phases x 2 directions: {impulse:g} N·s on the hand over {push_duration:g} s")
    trials = _pushes(c, nominal, snapshots, phases, impulse, push_duration, window)
    ratio, ratios = _ratio(trials) if trials else (float("nan"), [])
    inertia, inertias = _ratio(trials, "inverse_inertia") if trials else (float("nan"), [])
    stage("4/5 figures; 5/5 trajectory.npz, pushes.npz, HTML replay")
    _figure(out_dir, m, c, nominal, trials, ratio)
    _figure_tracking(out_dir, c, nominal)
    _save(out_dir, nominal, trials, html, c)
    runs = [nominal] + [tr["run"] for tr in trials]
    return {
        "hand_rms_mm": 1e3 * oc.loops.tracking_rms(nominal, c.t_plan, end),
        "compliance_ratio": ratio,
        "falls": int(sum(r.fell for r in runs)),
        "realtime_factor": float(nominal.realtime_factor),
        "hand_max_mm": 1e3 * float(nominal.errors[nominal.window(c.t_plan, end)].max()),
        "approach_rms_mm": 1e3 * oc.loops.tracking_rms(nominal, settle, c.t_plan),
        "plan_window_s": [c.t_plan, end],
        "compliance_ratio_per_phase": ratios,
        "inverse_inertia_ratio_per_phase": inertias,
        "compliance_ratio_over_inertia_ratio": ratio / inertia,
        "deviations": [{"phase_step": tr["phase_step"], "t_s": tr["t"], "direction": tr["direction"], "precision_per_mm2": tr["precision"],
                        "peak_mm": 1e3 * tr["response"].peak, "peak_time_s": tr["response"].peak_time,
                        "return_time_s": tr["response"].return_time, "final_mm": 1e3 * tr["response"].final} for tr in trials],  # fmt: skip
        "lqt_dt_s": m.dt,
        **_checks(c, runs),
    }
