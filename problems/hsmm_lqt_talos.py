"""The main job: LASA Snake -> HSMM -> Reference -> recursive LQT -> Talos right hand by strict IK.

Stages:
    1. demonstrations: LASA Snake, 5 demos, time-normalised, features [x, dx] (mm, mm/s);
    2. model: HSMM, 7 states, lognormal durations, explicit-duration EM;
    3. Reference: step-wise targets and full precisions of the most likely state sequence;
    4. controller: recursive LQT on a 2-D double integrator, from the demos' mean start and
       from perturbed starts (Fig. 12);
    5. IK: the planned path, scaled and placed in a vertical plane in front of Talos, tracked
       by the right hand with the strict hierarchy
       [feet held + CoM over the support polygon] > [right hand] > [posture],
       from ``half_sitting``;
    6. viewer: a self-contained Meshcat HTML animation, figures and an index.html.
"""

from __future__ import annotations

import html
import time
from contextlib import contextmanager
from pathlib import Path
from types import SimpleNamespace
from typing import Annotated, Any

import numpy as np

import occtrl as oc
from occtrl.options import Range
from occtrl.progress import stage
from occtrl.viz.plots import plot_activation, plot_hsmm_lqt, plot_stepwise_reference, plt, save_figure

from ._domains import N_LASA_DEMOS, POSITIVE, SEED

NAME = "hsmm_lqt_talos"
DESCRIPTION = "LASA Snake -> HSMM -> LQT -> Talos right hand by strict prioritized IK (the main job)"
DEFAULT = True

#: Side length of the square the handwriting is scaled into, in metres.
PATH_SIZE = 0.30


def _demo_errors(repro: np.ndarray, demos: list[np.ndarray]) -> tuple[float, float]:
    """RMS distance (mm) of a reproduction to the mean time-normalised demo, and its mean
    RMS distance to the individual demos."""
    mean_demo = np.mean([d[:, :2] for d in demos], axis=0)
    rms = lambda a: float(np.sqrt(np.mean(np.sum((repro[:, :2] - a) ** 2, axis=1))))  # noqa: E731
    return rms(mean_demo), float(np.mean([rms(d[:, :2]) for d in demos]))


def to_workspace(path_mm: np.ndarray, centre: np.ndarray, scale: float) -> np.ndarray:
    """Map 2-D handwriting (mm) into the vertical plane x = centre[0] in front of the robot:
    x1 -> -y (towards the robot's right), x2 -> +z; (T, 2) -> (T, 3) in metres."""
    p = np.empty((len(path_mm), 3))
    p[:, 0] = centre[0]
    p[:, 1] = centre[1] - scale * path_mm[:, 0]
    p[:, 2] = centre[2] + scale * path_mm[:, 1]
    return p


@contextmanager
def _timed(times: dict[str, float], key: str, message: str | None = None):
    """Time a stage into ``times[key]`` (s), announcing it on stderr."""
    if message:
        stage(message)
    t0 = time.perf_counter()
    yield
    times[key] = time.perf_counter() - t0


def _plan(n_states: int, T: int, n_demos: int, seed: int, R: float, times: dict[str, float]) -> SimpleNamespace:
    """Stages 1-4: demos, HSMM, Reference and recursive LQT (with 5 perturbed starts)."""
    rng = np.random.default_rng(seed)
    with _timed(times, "demos_s", "1/6 demonstrations: LASA Snake, [x, dx]"):
        demos = oc.data.lasa("Snake")[:n_demos].resample(T)
        X = demos.features(order=1)
        dt = float(np.mean([d.duration for d in demos])) / (T - 1)
    with _timed(times, "hsmm_fit_s", f"2/6 HSMM: {n_states} states, lognormal durations, explicit-duration EM"):
        hsmm = oc.models.HSMM(n_states=n_states, duration="lognormal", random_state=seed).fit(X)
    with _timed(times, "reference_lqt_s", "3/6 Reference from the HSMM state sequence; 4/6 recursive LQT"):
        ref = hsmm.reference(T=T, dt=dt)
        system = oc.control.Integrator(dim=2, order=2, dt=dt)
        x0 = np.mean([x[0] for x in X], axis=0)
        sol = oc.control.lqt(system, ref, R=R, x0=x0, method="recursive")
        extent = np.ptp(np.vstack([x[:, :2] for x in X]), axis=0)
        starts = [x0 + np.concatenate([rng.normal(scale=0.08 * extent), np.zeros(2)]) for _ in range(5)]
        repros = [sol.rollout(s)[0] for s in starts]
    return SimpleNamespace(X=X, dt=dt, hsmm=hsmm, ref=ref, sol=sol, extent=extent, repros=repros)


def _track(plan_mm: np.ndarray, extent: np.ndarray, approach_steps: int, dt: float, times: dict[str, float]) -> SimpleNamespace:
    """Stage 5: the plan placed in front of Talos and tracked by the right hand with the
    strict hierarchy [feet + CoM polygon] > [right hand] > [posture], from half_sitting."""
    with _timed(times, "robot_load_s", "5/6 strict IK on Talos: [feet + CoM polygon] > [right hand] > [posture]"):
        robot = oc.robots.load("talos")
    t0 = time.perf_counter()
    q = robot.q0.copy()
    hand_start = robot.frame_placement(q, "right_hand").translation.copy()
    scale = PATH_SIZE / float(np.max(extent))
    centre = np.array([hand_start[0] + 0.25, hand_start[1] + 0.05, hand_start[2] + 0.30])
    plan = to_workspace(plan_mm - plan_mm[-1], centre, scale)  # the target (origin) at centre
    a = np.linspace(0.0, 1.0, approach_steps)
    a = a**3 * (10 - 15 * a + 6 * a**2)  # min-jerk approach to the start of the plan
    targets = np.vstack([hand_start + (plan[0] - hand_start) * a[:, None], plan])
    feet = ("left_foot", "right_foot")
    hand = oc.ik.FrameTask(robot, "right_hand", mask="position")
    ik = oc.ik.IK(robot, levels=[[oc.ik.FrameTask(robot, f) for f in feet] + [oc.ik.SupportPolygonTask(robot)], [hand],
                                 [oc.ik.PostureTask(robot)]], mode="strict")  # fmt: skip
    path = oc.loops.TrajectoryPolicy(np.vstack([hand_start, targets]), dt)  # step k reaches targets[k]
    run = oc.loops.KinematicLoop(ik, [hand], dt).run(q, path, len(targets))
    hand_path = run.positions[1:]
    # joints that rest at a limit in half_sitting (the grippers) are left out of the margin
    margin, violation = oc.loops.joint_limit_margins(robot, run.q[1:], start=q)
    q_end = run.q[-1]
    times["ik_s"] = time.perf_counter() - t0
    return SimpleNamespace(robot=robot, qs=run.q, hand_path=hand_path, hand_start=hand_start, plan=plan, targets=targets, centre=centre,
                           track=np.linalg.norm(hand_path[approach_steps:] - plan, axis=1), drift=oc.loops.frame_drift(robot, q, q_end, feet),
                           step_times=run.step_times[:-1], margin=margin, violation=violation, com=robot.com(q_end))  # fmt: skip


def _figure_model(out_dir: Path, p: SimpleNamespace, n_demos: int, n_states: int) -> None:
    """Fig. 12 (top-left) and Fig. 13: demos, states and reproductions; activation and the
    step-wise reference."""
    fig, ax = plt.subplots(figsize=(6.5, 5.5))
    plot_hsmm_lqt(ax, [x[:, :2] for x in p.X], p.hsmm, [p.sol.x, *p.repros])
    ax.set_title(f"LASA Snake: {n_demos} demos, HSMM ({n_states} states), LQT from 5 perturbed starts")
    save_figure(fig, out_dir / "hsmm_lqt.png")

    T = len(p.sol.x)
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    t_ref = np.arange(T) * p.dt
    plot_activation(axes[0], t_ref, p.hsmm.activation(T))
    axes[0].set_title("HSMM state activation (forward variable, no observation)")
    sd = np.sqrt(p.ref.covariances()[:, :2, :2].diagonal(axis1=1, axis2=2))
    for dim in (0, 1):
        ax = axes[dim + 1]
        for x in p.X:
            ax.plot(t_ref, x[:, dim], color="0.6", lw=0.8)
        plot_stepwise_reference(ax, t_ref, p.ref.mu[:, dim], sd[:, dim], p.ref.states)
        for r in (p.sol.x, *p.repros):
            ax.plot(t_ref, r[:, dim], color="tab:red", lw=1.1)
        ax.set_ylabel(f"x{dim + 1} [mm]")
    for ax in axes[:2]:  # shared time axis: label it once, at the bottom
        ax.set_xlabel("")
    axes[2].set_xlabel("time [s]")
    axes[1].set_title("step-wise reference ± 1 sd (precision) and LQT reproductions")
    save_figure(fig, out_dir / "activation.png")


def _figure_hand(out_dir: Path, k: SimpleNamespace, approach_steps: int, dt: float) -> None:
    """The right hand's path (approach, then the plan) seen from the front, and its error."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 5))
    on_plan = k.hand_path[approach_steps - 1 :]
    approach_path = np.vstack([k.hand_start, k.hand_path[:approach_steps]])
    axes[0].plot(approach_path[:, 1], approach_path[:, 2], color="tab:orange", ls=":", lw=1.5,
                 label=f"approach from half_sitting (min-jerk, {approach_steps * dt:.1f} s; IK)")
    axes[0].plot(k.plan[:, 1], k.plan[:, 2], "k--", lw=1.5, label="LQT plan")
    axes[0].plot(on_plan[:, 1], on_plan[:, 2], color="tab:red", lw=1.0, label="right hand on the plan (IK)")
    axes[0].plot(*k.hand_start[1:], "ko", ms=4, label="hand at half_sitting")
    axes[0].plot(*k.plan[-1, 1:], "k*", ms=9, label="end of the plan (the LASA target)")
    axes[0].set_xlabel("y [m]")
    axes[0].set_ylabel("z [m]")
    axes[0].set_aspect("equal")
    axes[0].invert_xaxis()  # seen from the front of the robot
    axes[0].legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.13))  # below: never over the path
    axes[0].set_title(f"right hand, front view (plan in the plane x = {k.centre[0]:.2f} m)")
    axes[1].semilogy(np.arange(len(k.track)) * dt, np.maximum(1e3 * k.track, 1e-9), color="tab:red")
    axes[1].set_xlabel("time on the plan [s]")
    axes[1].set_ylabel("hand tracking error [mm]")
    axes[1].set_title(f"RMS {1e3 * np.sqrt(np.mean(k.track**2)):.3g} mm, feet drift {k.drift:.2g} m")
    axes[1].grid(alpha=0.3, which="both")
    save_figure(fig, out_dir / "hand_path.png")


def run(
    out_dir: Path,
    n_states: Annotated[int, Range(1, 30)] = 7,
    T: Annotated[int, Range(20, 2000)] = 200,
    n_demos: Annotated[int, N_LASA_DEMOS] = 5,
    approach_steps: Annotated[int, Range(1, 1000)] = 50,
    html: bool = True,
    seed: Annotated[int, SEED] = 0,
    R: Annotated[float, POSITIVE] = 1e-3,
) -> dict[str, Any]:
    """The main job (see the module docstring for the stages).

    Args:
        n_states: HSMM states.
        T: steps of the demos and of the plan.
        n_demos: number of LASA demonstrations used.
        approach_steps: IK steps of the min-jerk approach from half_sitting to the plan's start.
        html: write the Meshcat animation talos.html.
        seed: random seed.
        R: LQT control weight.
    """
    times: dict[str, float] = {}
    p = _plan(n_states, T, n_demos, seed, R, times)
    k = _track(p.sol.x[:, :2], p.extent, approach_steps, p.dt, times)
    with _timed(times, "figures_s", "6/6 figures, Meshcat HTML animation, index.html"):
        _figure_model(out_dir, p, n_demos, n_states)
        _figure_hand(out_dir, k, approach_steps, p.dt)
    with _timed(times, "html_s"):
        if html:
            with oc.viz.MeshcatViewer(k.robot, server=False) as viewer:
                viewer.draw_path("plan", k.plan)
                viewer.save_html(out_dir / "talos.html", k.qs, dt=p.dt, com=True, targets={"hand_target": np.vstack([k.targets[:1], k.targets])})
        np.savez(out_dir / "trajectory.npz", q=k.qs, plan=k.plan, hand=k.hand_path, lqt_x=p.sol.x, mu=p.ref.mu, Q=p.ref.Q, states=p.ref.states)
    repro_err_mean, repro_err_demos = _demo_errors(p.sol.x, p.X)
    metrics = {
        "reproduction_rms_to_mean_demo_mm": repro_err_mean,
        "reproduction_rms_to_demos_mm": repro_err_demos,
        "hand_tracking_rms_mm": 1e3 * float(np.sqrt(np.mean(k.track**2))),
        "hand_tracking_max_mm": 1e3 * float(k.track.max()),
        "feet_drift_m": k.drift,
        "joint_limit_margin_rad": k.margin,
        "joint_limit_violation_rad": k.violation,
        "joint_limits_ok": bool(k.violation <= 1e-9),
        "com_xy_m": k.com[:2].tolist(),
        "ik_step_median_ms": 1e3 * float(np.median(k.step_times)),
        "hsmm_log_likelihood": float(p.hsmm.score(p.X)),
        "hsmm_durations_steps": p.hsmm.expected_durations_.tolist(),
        "times_s": times,
    }
    _write_index(out_dir, metrics, html)
    return metrics


def _write_index(out_dir: Path, metrics: dict[str, Any], with_html: bool) -> None:
    rows = "".join(
        f"<tr><td>{html.escape(k)}</td><td>{html.escape(f'{v:.4g}' if isinstance(v, float) else str(v))}</td></tr>"
        for k, v in metrics.items()
        if not isinstance(v, dict)
    )
    rows += "".join(f"<tr><td>time: {html.escape(k)}</td><td>{v:.2f}</td></tr>" for k, v in metrics["times_s"].items())
    viewer = '<h2>Talos (Meshcat, offline)</h2><iframe src="talos.html" width="900" height="600"></iframe>' if with_html else ""
    page = f"""<!doctype html><html><head><meta charset="utf-8"><title>occtrl: {NAME}</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:auto}} img{{max-width:100%}} td{{padding:2px 12px}}</style></head>
<body><h1>LASA Snake &rarr; HSMM &rarr; LQT &rarr; Talos strict IK</h1>
<h2>Demonstrations, HSMM states and LQT reproductions (Fig. 12)</h2><img src="hsmm_lqt.png">
<h2>State activation and step-wise reference (Fig. 13)</h2><img src="activation.png">
<h2>Right-hand path against the plan</h2><img src="hand_path.png">
{viewer}
<h2>Metrics</h2><table>{rows}</table></body></html>"""
    (out_dir / "index.html").write_text(page, encoding="utf-8")
