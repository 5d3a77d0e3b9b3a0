"""MPC loop in simulation: Talos reaches with both hands for an object that moves (section 4.1, 4.5).

Demonstrations are GENERATED here, by a known expert controller plus noise: for random
object poses, recursive LQT on a 6-D double integrator (both hands) brings the hands
through a pre-grasp point behind each grasp point (at 70 % of the motion) to the grasp
points on the object's sides, and 3 mm of noise is added to the recorded positions. A
TP-GMM learns them in two frames (start: the hands' initial midpoint; object: its pose)
and, for each new object pose, gives the Reference (world targets and full precisions of
both hands over time). A task-space MPC on the 6-D double integrator (|a| <= 2 m/s^2,
|v| <= 0.6 m/s per axis, built once in CasADi, solved by OSQP/DAQP) replans at every
control step from the measured hands. On the physical plant (default, ``plant=mujoco``)
Talos stands on MuJoCo at 1 kHz and the whole-body inverse dynamics
[CoM, torso orientation] > [both hands] > [posture] tracks the MPC's next move between
replans (:class:`occtrl.loops.PhysicalLoop`), the hands' positions and velocities measured;
on the kinematic plant (``plant=kinematic``) the strict IK
[feet + CoM polygon] > [both hands] > [posture] moves the hands to the plan's next state
(:class:`occtrl.loops.KinematicLoop`, velocities from the last plan). Mid-motion the
object moves (the Reference is regenerated from the TP-GMM) and the torso is pushed: a
0.12 rad turn of the torso within one step on the kinematic plant, a push of
``push_impulse`` N·s on the torso over 0.1 s on the physical one.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace
from typing import Annotated, Any

import numpy as np
import pinocchio as pin

import occtrl as oc
from occtrl.options import Choices, Range
from occtrl.progress import stage
from occtrl.viz.plots import plt, save_figure

from ._domains import POSITIVE, SEED

NAME = "mpc_bimanual_talos"
DESCRIPTION = "TP-GMM Reference -> task-space MPC replanning every step -> inverse dynamics on MuJoCo Talos (or strict IK); moving object, torso push"

DT = 0.02  # control step, s
HALF_WIDTH = 0.20  # half the box width: grasp points at ±HALF_WIDTH on the object's y axis, m
PREGRASP = 0.08  # pre-grasp distance behind the grasp points, m
A_MAX, V_MAX = 2.0, 0.6
Pose = tuple[np.ndarray, float]  # an object pose: position (3,) in m and yaw in rad


def rot_z(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def grasp_points(p: np.ndarray, yaw: float, back: float = 0.0) -> np.ndarray:
    """Left and right grasp points (6,) of a box at ``p`` with ``yaw``, ``back`` m behind them."""
    R = rot_z(yaw)
    left = p + R @ np.array([-back, HALF_WIDTH, 0.0])
    right = p + R @ np.array([-back, -HALF_WIDTH, 0.0])
    return np.concatenate([left, right])


def frames_for(start_mid: np.ndarray, p_obj: np.ndarray, yaw: float, demo: int | None = None) -> oc.models.Frames:
    """Two frames on data [t, x_left, x_right]: the start (identity at the hands' midpoint)
    and the object (its yaw, at its position); time passes through unchanged."""
    A = np.zeros((2, 7, 7))
    b = np.zeros((2, 7))
    for j, (R, p) in enumerate(((np.eye(3), start_mid), (rot_z(yaw), p_obj))):
        A[j, 0, 0] = 1.0
        A[j, 1:4, 1:4] = A[j, 4:7, 4:7] = R
        b[j, 1:4] = b[j, 4:7] = p
    return oc.models.Frames(A, b, names=["start", "object"], demo=demo)


def expert_demo(system: oc.control.Integrator, start: np.ndarray, p_obj: np.ndarray, yaw: float, T: int) -> np.ndarray:
    """The known expert: LQT through the pre-grasp points at 70 % of T to the grasp points."""
    pre, grasp = grasp_points(p_obj, yaw, PREGRASP), grasp_points(p_obj, yaw)
    Qp = np.diag([1.0] * 6 + [0.0] * 6)
    Qend = np.diag([1.0] * 6 + [0.1] * 6)
    ref = oc.Reference.via_points(T, {int(0.7 * T): (np.concatenate([pre, np.zeros(6)]), Qp), -1: (np.concatenate([grasp, np.zeros(6)]), Qend)})
    x0 = np.concatenate([start, np.zeros(6)])
    return oc.control.lqt(system, ref, R=1e-6, x0=x0).x[:, :6]


def _figure(
    out_dir: Path, *, demos: list[np.ndarray], err_goal: np.ndarray, final_err: float, hand_log: np.ndarray, pose_a: Pose, pose_b: Pose,
    recovery: float, solve_times: list[float], t_all: np.ndarray, t_move: int, t_push: int, track: np.ndarray, u_log: np.ndarray, v_log: np.ndarray,
    unpushed: SimpleNamespace | None = None, title: str = "",
) -> None:
    """Hands in the top view, errors over time with the events, planned speeds and commands
    against their limits; the unpushed run (physical plant) dotted."""
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.8))
    for h, (name, c) in enumerate((("left", "tab:blue"), ("right", "tab:red"))):
        axes[0].plot(hand_log[:, 3 * h + 1], hand_log[:, 3 * h], color=c, label=f"{name} hand")
        if unpushed is not None:
            axes[0].plot(unpushed.hands[:, 3 * h + 1], unpushed.hands[:, 3 * h], color=c, ls=":", label=f"{name} hand, no push")
        for g, _pose, style in ((grasp_points(*pose_a), "before", "x"), (grasp_points(*pose_b), "after", "o")):
            axes[0].plot(g[3 * h + 1], g[3 * h], style, color=c, ms=9, mfc="none")
    for d in demos:
        axes[0].plot(d[:, 2], d[:, 1], color="0.8", lw=0.6, zorder=0)
        axes[0].plot(d[:, 5], d[:, 4], color="0.8", lw=0.6, zorder=0)
    axes[0].set_xlabel("y [m]")
    axes[0].set_ylabel("x [m] (forward)")
    axes[0].invert_xaxis()
    axes[0].set_title("top view: demos (grey), hands,\ngrasp points (x: first pose, o: after the move)")
    below = {"fontsize": 8, "loc": "upper center", "bbox_to_anchor": (0.5, -0.15), "ncol": 2}  # legends off the data
    axes[0].legend(**below)
    axes[1].semilogy(t_all, np.maximum(1e3 * err_goal, 1e-3), label="hands to grasp points")
    axes[1].semilogy(t_all, np.maximum(1e3 * track, 1e-3), label="hands to MPC plan")
    if unpushed is not None:
        axes[1].semilogy(t_all, np.maximum(1e3 * unpushed.err_goal, 1e-3), color="tab:blue", ls=":", label="hands to grasp points, no push")
    for tk, lab in ((t_move, "object moves"), (t_push, "torso push")):
        axes[1].axvline(tk * DT, color="k", ls="--", lw=0.8)
        axes[1].text(tk * DT, 1e3 * err_goal.max(), lab, fontsize=8, rotation=90, va="top")
    axes[1].set_xlabel("time [s]")
    axes[1].set_ylabel("error [mm]")
    axes[1].legend(**below)
    axes[1].set_title(f"final error {1e3 * final_err:.2f} mm, recovery {recovery:.2f} s")
    axes[2].plot(t_all, np.abs(v_log).max(axis=1), label="max |v| planned [m/s]")
    axes[2].plot(t_all, np.abs(u_log).max(axis=1) / A_MAX * V_MAX, label=f"max |a| commanded x {V_MAX / A_MAX:g} s [m/s]")
    axes[2].axhline(V_MAX, color="k", ls=":", lw=0.8, label=f"limits: |v| {V_MAX:g} m/s, |a| {A_MAX:g} m/s$^2$")
    axes[2].set_xlabel("time [s]")
    axes[2].set_ylabel("speed [m/s] (accelerations scaled)")
    axes[2].set_title(f"MPC solve: median {1e3 * np.median(solve_times):.2f} ms, max {1e3 * np.max(solve_times):.2f} ms")
    axes[2].legend(**below)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, out_dir / "mpc_bimanual.png")


def _demonstrations(
    *, n_demos: int, nominal: np.ndarray, rng: np.random.Generator, start: np.ndarray, start_mid: np.ndarray, steps: int,
    system: oc.control.Integrator, t_axis: np.ndarray,
) -> tuple[list[np.ndarray], list[oc.models.Frames]]:
    """Expert reaches (LQT through pre-grasp points, 3 mm noise) to random object poses, with their two frames (start, object)."""
    demos, frames = [], []
    for m in range(n_demos):
        p_obj = nominal + rng.uniform(-1, 1, 3) * np.array([0.08, 0.12, 0.08])
        yaw = rng.uniform(-0.35, 0.35)
        x = expert_demo(system, start, p_obj, yaw, steps) + rng.normal(scale=0.003, size=(steps, 6))
        demos.append(np.column_stack([t_axis, x]))
        frames.append(frames_for(start_mid, p_obj, yaw, demo=m))
    return demos, frames


def _goal_errors(hands: np.ndarray, t: np.ndarray, t_move: float, pose_a: Pose, pose_b: Pose) -> np.ndarray:
    """Per row, the larger of the two hands' distances to the grasp points of the pose the
    object has at ``t``."""
    goal = np.where((t < t_move - 1e-9)[:, None], grasp_points(*pose_a), grasp_points(*pose_b))
    return np.linalg.norm((hands - goal).reshape(-1, 2, 3), axis=2).max(axis=1)


def _torso_turn(robot: oc.robots.Robot) -> Callable[[np.ndarray], np.ndarray]:
    """The kinematic push: the torso's yaw joint turned by 0.12 rad within one step."""
    torso = robot.model.joints[robot.model.getJointId("torso_1_joint")].idx_v

    def push(q: np.ndarray) -> np.ndarray:
        dv = np.zeros(robot.nv)
        dv[torso] = 0.12
        return pin.integrate(robot.model, q, dv)

    return push


def _kinematic(robot: oc.robots.Robot, policy: oc.loops.MPCPolicy, steps: int, t_push: int) -> SimpleNamespace:
    """The kinematic loop: MPC -> strict IK [feet + CoM polygon] > [both hands] > [posture].
    Logs per control step k: the measured hands and their distance to the plan's next state."""
    feet = [oc.ik.FrameTask(robot, "left_foot"), oc.ik.FrameTask(robot, "right_foot")]
    hands = [oc.ik.FrameTask(robot, "left_hand", mask="position"), oc.ik.FrameTask(robot, "right_hand", mask="position")]
    ik = oc.ik.IK(robot, levels=[feet + [oc.ik.SupportPolygonTask(robot)], hands, [oc.ik.PostureTask(robot)]], mode="strict")
    run = oc.loops.KinematicLoop(ik, hands, DT).run(robot.q0, policy, steps, disturbances={t_push: _torso_turn(robot)}, progress=True)
    hand_log, plan_log = run.positions[:-1], run.reference[1:]
    track = np.linalg.norm((hand_log - plan_log).reshape(-1, 2, 3), axis=2).max(axis=1)
    return SimpleNamespace(run=run, t=run.t[:-1], hands=hand_log, plan=plan_log, v=run.reference_velocity[1:], track=track, q_end=run.q[-1])


def _physical(
    robot: oc.robots.Robot, plant: oc.sim.MujocoPlant, policy: oc.loops.MPCPolicy, duration: float, push: oc.sim.Push | None, stiffness: float
) -> SimpleNamespace:
    """The physical loop: MPC -> inverse dynamics [CoM, torso orientation] > [both hands] >
    [posture] -> MuJoCo. Logs per control step: the measured hands, the largest distance of a
    hand to the MPC's plan over the step (zero at the replan, which starts from the
    measurement)."""
    Acc = oc.inverse_dynamics.AccelerationTask
    hands = [Acc(oc.ik.FrameTask(robot, h, mask="position"), stiffness=stiffness) for h in ("left_hand", "right_hand")]
    levels = [[Acc(oc.ik.ComTask(robot), stiffness=100.0), Acc(oc.ik.FrameTask(robot, "torso_2_link", mask="orientation"), stiffness=100.0)],
              hands, [Acc(oc.ik.PostureTask(robot, plant.q0), stiffness=30.0)]]  # fmt: skip
    soles = [oc.inverse_dynamics.SoleContact.from_sole(s, friction=0.5) for s in plant.plant_model.soles]
    loop = oc.loops.PhysicalLoop(plant, oc.inverse_dynamics.InverseDynamics(robot, soles, levels, joint_friction=False), hands)
    run, _ = loop.run(policy, duration, pushes=[push] if push is not None else [], progress=True)
    k = np.floor(run.t / DT + 1e-9).astype(int)  # the control step of each plant row
    steps = np.unique(k)
    first = np.searchsorted(k, steps)
    err = run.errors.max(axis=1)
    track = np.maximum.reduceat(err, first)
    return SimpleNamespace(run=run, loop=loop, t=run.t[first], hands=run.positions[first], plan=run.reference[first], v=run.reference_velocity[first],
                           track=track, q_end=run.q[-1])  # fmt: skip


def _html(out_dir: Path, *, pose_a: Pose, pose_b: Pose, qs: np.ndarray, dt: float, robot: oc.robots.Robot) -> None:
    """The Meshcat page: Talos's motion and the grasp points before and after the object moves."""
    with oc.viz.MeshcatViewer(robot, server=False) as viewer:
        for g, nm in ((grasp_points(*pose_a), "grasp_before"), (grasp_points(*pose_b), "grasp_after")):
            viewer.draw_target(nm + "_left", g[:3], radius=0.02)
            viewer.draw_target(nm + "_right", g[3:], radius=0.02)
        viewer.save_html(out_dir / "talos_mpc.html", np.array(qs), dt=dt)


def run(
    out_dir: Path,
    n_demos: Annotated[int, Range(2, 100)] = 12,
    steps: Annotated[int, Range(20, 2000)] = 150,
    settle: Annotated[int, Range(0, 1000)] = 25,
    horizon: Annotated[int, Range(2, 200)] = 25,
    html: bool = True,
    seed: Annotated[int, SEED] = 0,
    solver: Annotated[str, Choices(("osqp", "daqp", "proxqp"), what="QP solver")] = "osqp",
    plant: Annotated[str, Choices(("mujoco", "kinematic"), what="plant")] = "mujoco",
    push_impulse: Annotated[float, Range(0.0, 200.0)] = 20.0,
    hand_stiffness: Annotated[float, POSITIVE] = 200.0,
    compare_unpushed: bool = True,
) -> dict[str, Any]:
    """TP-GMM on expert bimanual reaches in two frames (start, object); task-space MPC on the
    Reference it gives for the current object pose, replanned every step; Talos on MuJoCo
    through the whole-body inverse dynamics, or kinematically through the strict IK.

    Args:
        n_demos: expert demonstrations the TP-GMM is fitted on.
        steps: control steps of the task (and samples per demo).
        settle: steps after the task, holding the grasp.
        horizon: MPC horizon [steps].
        html: write the Meshcat animation.
        seed: random seed.
        solver: QP solver of the MPC.
        plant: "mujoco" (physics, inverse dynamics at 1 kHz) or "kinematic" (strict IK, q integrated).
        push_impulse: physical plant: lateral push on the torso at 1.6 s, N·s over 0.1 s.
        hand_stiffness: physical plant: stiffness (1/s²) of the hands between the MPC's replans.
        compare_unpushed: physical plant: also run without the push, to measure the hands' deviation from it.
    """
    rng = np.random.default_rng(seed)
    robot = oc.robots.load("talos") if plant == "kinematic" else None
    mujoco = oc.sim.MujocoPlant("talos") if plant == "mujoco" else None
    robot = robot or mujoco.robot
    start = np.concatenate([robot.frame_placement(robot.q0, h).translation for h in ("left_hand", "right_hand")])
    start_mid = 0.5 * (start[:3] + start[3:])
    nominal = start_mid + np.array([0.30, 0.0, 0.20])
    system = oc.control.Integrator(dim=6, order=2, dt=DT)
    t_axis = np.arange(steps) * DT

    stage(f"1/4 {n_demos} expert demonstrations (LQT through pre-grasp points, 3 mm noise) in two frames")
    demos, frames = _demonstrations(
        n_demos=n_demos, nominal=nominal, rng=rng, start=start, start_mid=start_mid, steps=steps, system=system, t_axis=t_axis,
    )
    t0 = time.perf_counter()
    tpgmm = oc.models.TPGMM(n_components=8, random_state=seed).fit(demos, frames)
    fit_time = time.perf_counter() - t0

    # the object during the task: it moves at 1.0 s
    pose_a = (nominal + np.array([0.03, -0.05, 0.02]), 0.15)
    pose_b = (nominal + np.array([-0.04, 0.06, -0.03]), -0.10)
    t_move, t_push = int(1.0 / DT), int(1.6 / DT)

    def reference_for(pose: Pose) -> oc.Reference:
        r = tpgmm.reference(frames=frames_for(start_mid, *pose), x_in=t_axis, out_dims=list(range(1, 7)), dt=DT, method="gmr")
        return r.embed(12, list(range(6)))

    stage("2/4 TP-GMM Reference for the object's pose; MPC built once in CasADi")
    schedule = [(0.0, reference_for(pose_a)), (t_move * DT, reference_for(pose_b))]  # the object moves at t_move
    policy = _mpc_policy(system, horizon, solver, plant, schedule, hand_stiffness)
    unpushed = None
    if plant == "kinematic":
        stage("3/4 closed loop: MPC replans every step, strict IK moves Talos")
        k = _kinematic(robot, policy, steps + settle, t_push)
    else:
        stage(f"3/4 closed loop on MuJoCo: MPC replans every {DT:g} s, inverse dynamics at 1 kHz; torso push {push_impulse:g} N·s")
        push = oc.sim.Push("torso", [0.0, push_impulse, 0.0], 0.1, t_push * DT)
        k = _physical(robot, mujoco, policy, (steps + settle) * DT, push, hand_stiffness)
        if compare_unpushed:
            stage("    the same run without the push (a fresh MPC of the same build)")
            mujoco.reset()
            again = _mpc_policy(system, horizon, solver, plant, schedule, hand_stiffness)
            unpushed = _physical(robot, mujoco, again, (steps + settle) * DT, None, hand_stiffness)
            unpushed.err_goal = _goal_errors(unpushed.hands, unpushed.t, t_move * DT, pose_a, pose_b)
    return _outputs(out_dir, k, policy, robot, demos, pose_a, pose_b, t_move, t_push, fit_time, html, plant, unpushed)


def _mpc_policy(
    system: oc.control.Integrator, horizon: int, solver: str, plant: str, schedule: list[tuple[float, oc.Reference]], stiffness: float
) -> oc.loops.MPCPolicy:
    """The MPC (bounded accelerations and velocities, built once) as a policy. Under physics a
    push can leave the measured velocities beyond the bounds, where the hard QP is
    infeasible: those steps are solved again with the velocity bounds soft (exact penalty)."""
    options = dict(horizon=horizon, R=1e-4, u_min=-A_MAX, u_max=A_MAX, x_min=np.r_[np.full(6, -np.inf), np.full(6, -V_MAX)],
                   x_max=np.r_[np.full(6, np.inf), np.full(6, V_MAX)], solver=solver)  # fmt: skip
    if plant == "kinematic":
        return oc.loops.MPCPolicy(oc.control.MPC(system, **options), schedule, stiffness=stiffness)
    return oc.loops.MPCPolicy(oc.control.MPC(system, **options, on_failure="previous"), schedule, stiffness=stiffness,
                              fallback=oc.control.MPC(system, **options, soft=(1e2, 1e4)))  # fmt: skip


def _outputs(out_dir: Path, k: SimpleNamespace, policy: oc.loops.MPCPolicy, robot: oc.robots.Robot, demos: list[np.ndarray], pose_a: Pose,
             pose_b: Pose, t_move: int, t_push: int, fit_time: float, html: bool, plant: str,
             unpushed: SimpleNamespace | None = None) -> dict[str, Any]:  # fmt: skip
    """Stage 4: metrics, figure, Meshcat page, arrays."""
    stage("4/4 figure and Meshcat HTML")
    res = policy.results
    u_log = np.array([r.u for r in res])
    v_log = np.array([r.plan_x[1][6:] if r.plan_x is not None else np.full(6, np.nan) for r in res])
    solve_times = [r.solve_time for r in res]
    err_goal = _goal_errors(k.hands, k.t, t_move * DT, pose_a, pose_b)
    final = np.concatenate([robot.frame_placement(k.q_end, h).translation for h in ("left_hand", "right_hand")])
    final_err = float(np.linalg.norm((final - grasp_points(*pose_b)).reshape(2, 3), axis=1).max())
    # recovery: first step after the push where the hands are back to their pre-push
    # tracking of the MPC plan (within 1.2 x its median over the previous 0.4 s, or 5 mm)
    level = max(5e-3, 1.2 * float(np.median(k.track[t_push - 20 : t_push])))
    recovery = oc.loops.recovery_time(k.track, np.arange(len(k.track)) * DT, t_push * DT, level)
    recovery = float(np.round(recovery / DT) * DT) if np.isfinite(recovery) else recovery  # whole control steps
    _figure(
        out_dir, demos=demos, err_goal=err_goal, final_err=final_err, hand_log=k.hands, pose_a=pose_a, pose_b=pose_b, recovery=recovery,
        solve_times=solve_times, t_all=np.arange(len(k.track)) * DT, t_move=t_move, t_push=t_push, track=k.track, u_log=u_log, v_log=v_log,
        unpushed=unpushed, title=f"{plant} plant" + (", dotted: the same run without the push" if unpushed is not None else ""),
    )
    physical = plant == "mujoco"
    if html:
        qs, dt = k.run.trajectory.frames(fps=25) if physical else (k.run.q, DT)
        _html(out_dir, pose_a=pose_a, pose_b=pose_b, qs=qs, dt=dt, robot=robot)
    np.savez(out_dir / "mpc_bimanual.npz", q=k.run.q, hands=k.hands, plan=k.plan, u=u_log)
    metrics = {
        "final_hand_error_mm": 1e3 * final_err,
        "velocity_violation_m_s": float(max(0.0, np.nanmax(np.abs(v_log)) - V_MAX)),
        "acceleration_violation_m_s2": float(max(0.0, np.abs(u_log).max() - A_MAX)),
        "replan_median_ms": 1e3 * float(np.median(solve_times)),
        "replan_max_ms": 1e3 * float(np.max(solve_times)),
        "recovery_after_push_s": recovery,
        "tpgmm_fit_s": fit_time,
        "mpc_status_last": res[-1].status,
    }
    if physical:
        tr = k.run.trajectory
        tr.save(out_dir / "trajectory.npz")
        effort = k.loop.wbc.effort_limit
        on = effort > 0
        metrics.update(plant="mujoco", mpc_soft_steps=policy.fallbacks,
                       fell=bool(tr.fell), fall_reason=tr.fall_reason, realtime_factor=float(tr.realtime_factor),
                       peak_plan_error_after_push_mm=1e3 * float(k.track[t_push:].max()),
                       hands_level_relaxed_steps=int(k.run.relaxed.sum()),
                       torque_limit_ratio=float(np.abs(tr.extra["tau_commanded"][:, on] / effort[on]).max()),
                       min_normal_force_N=float(tr.contact_forces[:, :, 2].min()))  # fmt: skip
    if unpushed is not None:  # the push's effect: the hands against the unpushed run at the same times
        n = min(len(k.run.t), len(unpushed.run.t))
        dev = np.linalg.norm((k.run.positions[:n] - unpushed.run.positions[:n]).reshape(n, 2, 3), axis=2).max(axis=1)
        after = k.run.t[:n] >= t_push * DT - 1e-9
        peak = float(dev[after].max())
        above = np.flatnonzero(after & (dev > 0.1 * peak))
        metrics.update(push_deviation_peak_mm=1e3 * peak, push_deviation_peak_time_s=float(k.run.t[:n][after][np.argmax(dev[after])] - t_push * DT),
                       push_return_s=float(k.run.t[above[-1] + 1] - t_push * DT) if above[-1] + 1 < n else float("nan"),
                       push_deviation_final_mm=1e3 * float(dev[-1]))  # fmt: skip
    return metrics
