"""MPC loop in simulation: Talos reaches with both hands for an object that moves (section 4.1, 4.5).

Demonstrations are GENERATED here, by a known expert controller plus noise: for random
object poses, recursive LQT on a 6-D double integrator (both hands) brings the hands
through a pre-grasp point behind each grasp point (at 70 % of the motion) to the grasp
points on the object's sides, and 3 mm of noise is added to the recorded positions. A
TP-GMM learns them in two frames (start: the hands' initial midpoint; object: its pose)
and, for each new object pose, gives the Reference (world targets and full precisions of
both hands over time). A task-space MPC on the 6-D double integrator (|a| <= 2 m/s^2,
|v| <= 0.6 m/s per axis, built once in CasADi, solved by OSQP/DAQP) replans at every
control step from the measured hand positions; the strict IK
[feet + CoM polygon] > [both hands] > [posture] turns its next hand positions into joint
motion of a kinematically integrated Talos. Mid-motion the object moves (the Reference is
regenerated from the TP-GMM) and a push rotates the torso.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import pinocchio as pin

import occtrl as oc
from occtrl.options import Choices, Range
from occtrl.progress import Progress, stage
from occtrl.viz.plots import plt, save_figure

from ._domains import SEED

NAME = "mpc_bimanual_talos"
DESCRIPTION = "TP-GMM Reference -> task-space MPC replanning every step -> strict IK on Talos; moving object, torso push"

DT = 0.02  # control step, s
HALF_WIDTH = 0.20  # half the box width: grasp points at ±HALF_WIDTH on the object's y axis, m
PREGRASP = 0.08  # pre-grasp distance behind the grasp points, m
A_MAX, V_MAX = 2.0, 0.6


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
    out_dir: Path, *, demos: Any, err_goal: Any, final_err: Any, hand_log: Any, pose_a: Any, pose_b: Any, recovery: Any, solve_times: Any, t_all: Any,
    t_move: Any, t_push: Any, track: Any, u_log: Any, v_log: Any,
) -> None:
    """Hands in the top view, errors over time with the events, planned speeds and commands against their limits."""
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.8))
    for h, (name, c) in enumerate((("left", "tab:blue"), ("right", "tab:red"))):
        axes[0].plot(hand_log[:, 3 * h + 1], hand_log[:, 3 * h], color=c, label=f"{name} hand")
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
    fig.tight_layout()
    save_figure(fig, out_dir / "mpc_bimanual.png")


def _demonstrations(*, n_demos: Any, nominal: Any, rng: Any, start: Any, start_mid: Any, steps: Any, system: Any, t_axis: Any) -> Any:
    """Expert reaches (LQT through pre-grasp points, 3 mm noise) to random object poses, with their two frames (start, object)."""
    demos, frames = [], []
    for m in range(n_demos):
        p_obj = nominal + rng.uniform(-1, 1, 3) * np.array([0.08, 0.12, 0.08])
        yaw = rng.uniform(-0.35, 0.35)
        x = expert_demo(system, start, p_obj, yaw, steps) + rng.normal(scale=0.003, size=(steps, 6))
        demos.append(np.column_stack([t_axis, x]))
        frames.append(frames_for(start_mid, p_obj, yaw, demo=m))
    return demos, frames


def _closed_loop(
    *, hands: Any, ik: Any, mpc: Any, pose_a: Any, pose_b: Any, q: Any, robot: Any, settle: Any, start: Any, steps: Any, t_move: Any, t_push: Any,
    torso: Any, ref: oc.Reference, reference_for: Any,
) -> Any:
    """The closed loop: the MPC replans from the measured hands every step, the strict IK
    follows its next state; the object moves at ``t_move`` (a new Reference from
    ``reference_for``), a push turns the torso at ``t_push``."""
    x = np.concatenate([start, np.zeros(6)])
    qs, hand_log, plan_log, u_log, v_log, solve_times, err_goal = [q.copy()], [], [], [], [], [], []
    goal = grasp_points(*pose_a)
    for k in Progress(range(steps + settle), "MPC steps"):  # then hold: the MPC pads the reference
        if k == t_move:
            ref = reference_for(pose_b)
            goal = grasp_points(*pose_b)
        if k == t_push:  # a push rotates the torso by 0.12 rad within one step
            dv = np.zeros(robot.nv)
            dv[robot.model.joints[torso].idx_v] = 0.12
            q = pin.integrate(robot.model, q, dv)
        meas = np.concatenate([robot.frame_placement(q, h).translation for h in ("left_hand", "right_hand")])
        x = np.concatenate([meas, x[6:]])  # measured positions, velocities from the last plan
        res = mpc.solve(k, x, ref)
        u = res.u
        solve_times.append(res.solve_time)
        nxt = res.plan_x[1]
        for h, task in enumerate(hands):
            task.set_target(nxt[3 * h : 3 * h + 3])
        q, info = ik.step(q, DT)
        qs.append(q.copy())
        x = nxt.copy()
        hand_log.append(meas)
        plan_log.append(nxt[:6])
        u_log.append(u)
        v_log.append(nxt[6:])
        err_goal.append(max(np.linalg.norm(meas[:3] - goal[:3]), np.linalg.norm(meas[3:] - goal[3:])))
    return q, qs, hand_log, plan_log, u_log, v_log, solve_times, err_goal, goal, res.status


def _controllers(*, horizon: Any, robot: Any, solver: Any, system: Any) -> Any:
    """The MPC (bounded accelerations and velocities, built once) and the strict IK:
    [feet + CoM polygon] > [both hands] > [posture]."""
    mpc = oc.control.MPC(system, horizon=horizon, R=1e-4, u_min=-A_MAX, u_max=A_MAX,
                         x_min=np.r_[np.full(6, -np.inf), np.full(6, -V_MAX)], x_max=np.r_[np.full(6, np.inf), np.full(6, V_MAX)],
                         solver=solver)
    feet = [oc.ik.FrameTask(robot, "left_foot"), oc.ik.FrameTask(robot, "right_foot")]
    hands = [oc.ik.FrameTask(robot, "left_hand", mask="position"), oc.ik.FrameTask(robot, "right_hand", mask="position")]
    ik = oc.ik.IK(robot, levels=[feet + [oc.ik.SupportPolygonTask(robot)], hands, [oc.ik.PostureTask(robot)]], mode="strict")
    torso = robot.model.getJointId("torso_1_joint")
    return mpc, hands, ik, torso


def _errors(*, goal: Any, hand_log: Any, plan_log: Any, q: Any, robot: Any, t_push: Any) -> Any:
    """Final hand error, tracking error of the MPC plan, and the recovery time after the push
    (the first step back within 1.2 x the pre-push tracking error, or 5 mm)."""
    final = np.concatenate([robot.frame_placement(q, h).translation for h in ("left_hand", "right_hand")])
    final_err = max(np.linalg.norm(final[:3] - goal[:3]), np.linalg.norm(final[3:] - goal[3:]))
    track = np.linalg.norm((hand_log - plan_log).reshape(-1, 2, 3), axis=2).max(axis=1)
    # recovery: first step after the push where the hands are back to their pre-push
    # tracking of the MPC plan (within 1.2 x its median over the previous 0.4 s, or 5 mm)
    level = max(5e-3, 1.2 * float(np.median(track[t_push - 20 : t_push])))
    after = np.flatnonzero(track[t_push + 1 :] < level)
    recovery = float((after[0] + 1) * DT) if after.size else float("inf")
    return final_err, track, recovery


def _html(out_dir: Path, *, pose_a: Any, pose_b: Any, qs: Any, robot: Any) -> None:
    """The Meshcat page: Talos's motion and the grasp points before and after the object moves."""
    with oc.viz.MeshcatViewer(robot, server=False) as viewer:
        for g, nm in ((grasp_points(*pose_a), "grasp_before"), (grasp_points(*pose_b), "grasp_after")):
            viewer.draw_target(nm + "_left", g[:3], radius=0.02)
            viewer.draw_target(nm + "_right", g[3:], radius=0.02)
        viewer.save_html(out_dir / "talos_mpc.html", np.array(qs), dt=DT)


def run(
    out_dir: Path,
    n_demos: Annotated[int, Range(2, 100)] = 12,
    steps: Annotated[int, Range(20, 2000)] = 150,
    settle: Annotated[int, Range(0, 1000)] = 25,
    horizon: Annotated[int, Range(2, 200)] = 25,
    html: bool = True,
    seed: Annotated[int, SEED] = 0,
    solver: Annotated[str, Choices(("osqp", "daqp", "proxqp"), what="QP solver")] = "osqp",
) -> dict[str, Any]:
    """TP-GMM on expert bimanual reaches in two frames (start, object); task-space MPC on the
    Reference it gives for the current object pose, replanned every step; strict IK on Talos.

    Args:
        n_demos: expert demonstrations the TP-GMM is fitted on.
        steps: control steps of the task (and samples per demo).
        settle: steps after the task, holding the grasp.
        horizon: MPC horizon [steps].
        html: write the Meshcat animation.
        seed: random seed.
        solver: QP solver of the MPC.
    """
    rng = np.random.default_rng(seed)
    robot = oc.robots.load("talos")
    q = robot.q0.copy()
    start = np.concatenate([robot.frame_placement(q, h).translation for h in ("left_hand", "right_hand")])
    start_mid = 0.5 * (start[:3] + start[3:])
    nominal = start_mid + np.array([0.30, 0.0, 0.20])
    system = oc.control.Integrator(dim=6, order=2, dt=DT)
    t_axis = np.arange(steps) * DT
    t_all = np.arange(steps + settle) * DT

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

    def reference_for(pose: tuple[np.ndarray, float]) -> oc.Reference:
        r = tpgmm.reference(frames=frames_for(start_mid, *pose), x_in=t_axis, out_dims=list(range(1, 7)), dt=DT, method="gmr")
        return r.embed(12, list(range(6)))

    stage("2/4 TP-GMM Reference for the object's pose; MPC built once in CasADi")
    ref = reference_for(pose_a)
    mpc, hands, ik, torso = _controllers(horizon=horizon, robot=robot, solver=solver, system=system)

    stage("3/4 closed loop: MPC replans every step, strict IK moves Talos")
    q, qs, hand_log, plan_log, u_log, v_log, solve_times, err_goal, goal, mpc_status = _closed_loop(
        hands=hands, ik=ik, mpc=mpc, pose_a=pose_a, pose_b=pose_b, q=q, robot=robot, settle=settle, start=start, steps=steps, t_move=t_move,
        t_push=t_push, torso=torso, ref=ref, reference_for=reference_for,
    )
    hand_log, plan_log = np.array(hand_log), np.array(plan_log)
    u_log, v_log, err_goal = np.array(u_log), np.array(v_log), np.array(err_goal)
    final_err, track, recovery = _errors(goal=goal, hand_log=hand_log, plan_log=plan_log, q=q, robot=robot, t_push=t_push)

    stage("4/4 figure and Meshcat HTML")
    _figure(
        out_dir, demos=demos, err_goal=err_goal, final_err=final_err, hand_log=hand_log, pose_a=pose_a, pose_b=pose_b, recovery=recovery,
        solve_times=solve_times, t_all=t_all, t_move=t_move, t_push=t_push, track=track, u_log=u_log, v_log=v_log,
    )
    if html:
        _html(out_dir, pose_a=pose_a, pose_b=pose_b, qs=qs, robot=robot)
    np.savez(out_dir / "mpc_bimanual.npz", q=np.array(qs), hands=hand_log, plan=plan_log, u=u_log)
    return {
        "final_hand_error_mm": 1e3 * final_err,
        "velocity_violation_m_s": float(max(0.0, np.abs(v_log).max() - V_MAX)),
        "acceleration_violation_m_s2": float(max(0.0, np.abs(u_log).max() - A_MAX)),
        "replan_median_ms": 1e3 * float(np.median(solve_times)),
        "replan_max_ms": 1e3 * float(np.max(solve_times)),
        "recovery_after_push_s": recovery,
        "tpgmm_fit_s": fit_time,
        "mpc_status_last": mpc_status,
    }
