"""Fig. 16: weighted least-squares IK on a planar arm, with joint-space weights (right
pseudoinverse, eq. 6) and with task-space weights (left pseudoinverse, eq. 5)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import numpy as np
import pinocchio as pin

from occtrl.ik import IK, FrameTask
from occtrl.options import Range
from occtrl.robots import Robot, planar_arm
from occtrl.viz.plots import plt, save_figure

NAME = "ik_weights"
DESCRIPTION = "Fig. 16: weighted IK on a planar 3-link arm, joint-space weights vs task-space weights (soft priorities)"

PLANAR = [1, 1, 0, 0, 0, 0]  # x, y rows of a frame task: the arm moves in the horizontal plane
Q0 = np.array([-0.4, 1.2, 1.0])  # rad
DT = 0.05  # s per IK step


def _points(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Base, joints and tool in the plane, shape (n + 2, 2) (m)."""
    names = [f"link{i + 1}" for i in range(robot.model.nq)] + ["tool"]
    return np.array([[0.0, 0.0]] + [robot.frame_placement(q, n).translation[:2] for n in names])


def _jacobian(robot: Robot, q: np.ndarray, frame: str) -> np.ndarray:
    """Planar (x, y) Jacobian of a frame's position, (2, nq), in the world axes."""
    pin.computeJointJacobians(robot.model, robot.data, q)
    pin.framesForwardKinematics(robot.model, robot.data, q)
    J = pin.getFrameJacobian(robot.model, robot.data, robot.model.getFrameId(frame), pin.LOCAL_WORLD_ALIGNED)
    return J[:2]


def _run(robot: Robot, tasks: list[FrameTask], joint_weight: np.ndarray | None, steps: int) -> tuple[np.ndarray, np.ndarray]:
    ik = IK(robot, [tasks], mode="weighted", level_weights=[1.0], joint_weight=joint_weight, damping=1e-8,
            correct_top_level=False)  # no projection onto the (only) level: the weights alone decide
    q, qs = Q0.copy(), [Q0.copy()]
    for _ in range(steps):
        q, _ = ik.step(q, DT)
        qs.append(q.copy())
    first = qs[1] - qs[0]
    return np.array(qs), first


def _draw_arm(ax: Any, robot: Robot, qs: np.ndarray, color: str, n_snap: int = 6) -> None:
    for i, k in enumerate(np.linspace(0, len(qs) - 1, n_snap).astype(int)):
        p = _points(robot, qs[k])
        a = 0.15 + 0.85 * i / (n_snap - 1)
        ax.plot(p[:, 0], p[:, 1], "-o", color=color, alpha=a, lw=2.5 if i == n_snap - 1 else 1.2, ms=4)
    tool = np.array([_points(robot, q)[-1] for q in qs])
    ax.plot(tool[:, 0], tool[:, 1], ":", color=color, lw=1)
    ax.plot(0, 0, "ks", ms=8)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)


def _joint_space_weights(robot: Robot, target: np.ndarray, steps: int, gain: float, out: dict[str, Any]) -> list[tuple[str, np.ndarray]]:
    """Fig. 16 middle: one reaching task under three joint-space weights; the first step
    against the weighted right pseudoinverse. Metrics go to ``out``; returns the runs."""
    joint_cases = [("W$^q$ = diag(1, 1, 1)", np.ones(3)), ("W$^q$ = diag(0.05, 1, 1)", np.array([0.05, 1.0, 1.0])),
                   ("W$^q$ = diag(1, 1, 0.05)", np.array([1.0, 1.0, 0.05]))]
    x0 = robot.frame_placement(Q0, "tool").translation
    dx = gain * (target - x0)[:2]
    J = _jacobian(robot, Q0, "tool")
    joint_runs = []
    err_right = 0.0
    for label, w in joint_cases:
        task = FrameTask(robot, "tool", mask=PLANAR, gain=gain)
        task.set_target(target)
        qs, first = _run(robot, [task], w, steps)
        W = np.diag(w)
        closed = W @ J.T @ np.linalg.solve(J @ W @ J.T, dx)  # Fig. 16 middle: right pseudoinverse
        err_right = max(err_right, float(np.max(np.abs(first - closed)) / np.max(np.abs(closed))))
        joint_runs.append((label, qs))
    travel = [np.abs(qs[-1] - qs[0]) for _, qs in joint_runs]
    out["tool_error_joint_weights_mm"] = [
        1e3 * float(np.linalg.norm(robot.frame_placement(qs[-1], "tool").translation[:2] - target[:2])) for _, qs in joint_runs]
    out["joint1_travel_ratio"] = float(travel[1][0] / travel[0][0])  # base joint weighted down
    out["joint3_travel_ratio"] = float(travel[2][2] / travel[0][2])  # wrist weighted down
    out["right_pinv_rel_error"] = err_right

    return joint_runs


def _task_space_weights(
    robot: Robot, steps: int, gain: float, out: dict[str, Any]
) -> tuple[list[tuple[str, np.ndarray]], np.ndarray, np.ndarray, list[float], list[float]]:
    """Fig. 16 bottom: conflicting tool and joint-3 targets under three task-space weights;
    the first step against the weighted left pseudoinverse."""
    x0 = robot.frame_placement(Q0, "tool").translation
    tool_t, elbow_t = np.array([0.9, 0.9, 0.0]), np.array([-0.3, 0.3, 0.0])
    task_cases = [("W$^x$: tool 1, joint 3 1", 1.0, 1.0), ("W$^x$: tool 100, joint 3 1", 100.0, 1.0), ("W$^x$: tool 1, joint 3 100", 1.0, 100.0)]
    Jt, Je = _jacobian(robot, Q0, "tool"), _jacobian(robot, Q0, "link3")
    Js = np.vstack([Jt, Je])
    xs_dot = gain * np.r_[(tool_t - x0)[:2], (elbow_t - robot.frame_placement(Q0, "link3").translation)[:2]]
    task_runs, err_left = [], 0.0
    tool_err, elbow_err = [], []
    for label, wt, we in task_cases:
        t1 = FrameTask(robot, "tool", mask=PLANAR, weight=wt, gain=gain)
        t1.set_target(tool_t)
        t2 = FrameTask(robot, "link3", mask=PLANAR, weight=we, gain=gain)
        t2.set_target(elbow_t)
        qs, first = _run(robot, [t1, t2], None, steps)
        Wx = np.diag([wt, wt, we, we])
        closed = np.linalg.solve(Js.T @ Wx @ Js, Js.T @ Wx @ xs_dot)  # Fig. 16 bottom: left pseudoinverse
        err_left = max(err_left, float(np.max(np.abs(first - closed)) / np.max(np.abs(closed))))
        task_runs.append((label, qs))
        tool_err.append(1e3 * float(np.linalg.norm(robot.frame_placement(qs[-1], "tool").translation[:2] - tool_t[:2])))
        elbow_err.append(1e3 * float(np.linalg.norm(robot.frame_placement(qs[-1], "link3").translation[:2] - elbow_t[:2])))
    out["left_pinv_rel_error"] = err_left
    out["tool_error_task_weights_mm"] = tool_err
    out["joint3_error_task_weights_mm"] = elbow_err

    return task_runs, tool_t, elbow_t, tool_err, elbow_err


def _figure(
    out_dir: Path, robot: Robot, target: np.ndarray, joint_runs: list[tuple[str, np.ndarray]],
    task: tuple[list[tuple[str, np.ndarray]], np.ndarray, np.ndarray, list[float], list[float]],
) -> None:
    """Fig. 16: the arm and its variables, the joint-space and the task-space weightings."""
    task_runs, tool_t, elbow_t, tool_err, elbow_err = task
    fig = plt.figure(figsize=(14, 13))
    gs = fig.add_gridspec(3, 3, height_ratios=[0.9, 1, 1], hspace=0.6)
    ax = fig.add_subplot(gs[0, 1])
    p = _points(robot, Q0)
    ax.plot(p[:, 0], p[:, 1], "-o", color="k", lw=2.5, ms=6)
    for i in range(3):
        ax.annotate(f"$q_{i + 1}$", p[i + 1] + ([-0.13, 0.0] if i == 2 else [0.04, 0.04]), fontsize=12)  # p[0]: base
    ax.annotate(r"$x$ (tool)", p[-1] + [-0.25, 0.03], fontsize=11)
    ax.plot(*target[:2], "*", color="tab:red", ms=14)
    ax.annotate("target", target[:2] + [0.03, 0.05], color="tab:red")
    ax.set_xlim(-0.15, 1.1)
    ax.set_ylim(-0.3, 0.8)
    ax.plot(0, 0, "ks", ms=8)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(r"variables: joint angles $q$ [rad], tool position $x = f(q)$ [m], $\dot x = J(q)\,\dot q$ (eq. 72)", fontsize=10)
    ax.grid(alpha=0.3)
    colors = ["tab:blue", "tab:orange", "tab:green"]
    for c, ((label, qs), col) in enumerate(zip(joint_runs, colors)):
        ax = fig.add_subplot(gs[1, c])
        _draw_arm(ax, robot, qs, col)
        ax.plot(*target[:2], "*", color="tab:red", ms=14)
        tr = np.abs(qs[-1] - qs[0])
        ax.set_title(f"{label}\njoint travel {tr[0]:.2f}, {tr[1]:.2f}, {tr[2]:.2f} rad", fontsize=10)
        ax.set_xlim(-0.15, 1.1)
        ax.set_ylim(-0.5, 0.8)
        if c == 0:
            row1 = ax
    for c, ((label, qs), col) in enumerate(zip(task_runs, colors)):
        ax = fig.add_subplot(gs[2, c])
        _draw_arm(ax, robot, qs, col)
        ax.plot(*tool_t[:2], "*", color="tab:red", ms=14, label="tool target")
        ax.plot(*elbow_t[:2], "P", color="tab:purple", ms=12, label="joint-3 target")
        ax.set_title(f"{label}\ntool error {tool_err[c]:.0f} mm, joint-3 error {elbow_err[c]:.0f} mm", fontsize=10)
        ax.set_xlim(-0.5, 1.1)
        ax.set_ylim(-0.3, 1.1)
        if c == 0:
            ax.legend(fontsize=8, loc="lower right")
            row2 = ax
    fig.text(0.5, row1.get_position().y1 + 0.045, r"joint-space weights: $\dot q = W^q J^T (J W^q J^T)^{-1} \dot x$ "
             r"(one reaching task; a small weight keeps a joint still)",
             ha="center", fontsize=11)
    fig.text(0.5, row2.get_position().y1 + 0.045, r"task-space weights: $\dot q = (J^T W^x J)^{-1} J^T W^x \dot x$ "
             r"(tool and joint-3 targets in conflict: soft priorities)",
             ha="center", fontsize=11)
    save_figure(fig, out_dir / "ik_weights.png")


def run(
    out_dir: Path,
    steps: Annotated[int, Range(1, 10000)] = 150,
    gain: Annotated[float, Range(0.0, 1.0, open_lo=True)] = 0.05,
) -> dict[str, Any]:
    """Planar 3-link arm (0.5 m links), ``steps`` weighted-IK steps of ``DT`` s, each task
    removing ``gain`` of its error per step. Joint-space weights: one reaching task, weights
    W^q = diag(1, 1, 1), diag(0.05, 1, 1) (base joint barely used), diag(1, 1, 0.05).
    Task-space weights: the tool and joint 3 (the elbow of the last link) get conflicting targets; the level
    is a weighted least squares of both (the arm cannot satisfy them together).

    Args:
        steps: IK steps.
        gain: fraction of each task's error removed per step.
    """
    robot = planar_arm(3)
    target = np.array([0.9, 0.3, 0.0])
    out: dict[str, Any] = {}
    joint_runs = _joint_space_weights(robot, target, steps, gain, out)
    task = _task_space_weights(robot, steps, gain, out)
    _figure(out_dir, robot, target, joint_runs, task)
    return out
