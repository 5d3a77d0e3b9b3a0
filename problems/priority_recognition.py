"""Recognizing a task hierarchy from Talos joint motion (section 4.4, ref. [29]).

Demonstrations: nullspace IK on Talos (feet held on top), true hierarchy right-hand position >
CoM > rest posture, with moving hand and CoM targets; candidates: feet (known top level), the
three true tasks and two distractors with their own moving targets (left-hand position, head
orientation). Recognition by nullspace residuals, on the exact motion and with joint-velocity
noise.

What the motion can tell: the hand and CoM tasks are both fully achieved (Talos has the joints
for both), so either explains the motion at the top and the recognition reports them tied at
level 1; the posture, in conflict with everything above it, is ordered last without ambiguity,
and the distractors are rejected. The demonstrator runs without joint limits (a saturated joint
breaks the exact hierarchy); the metrics report that it never left them."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import numpy as np
import pinocchio as pin

from occtrl.ik import IK, ComTask, FrameTask, PostureTask
from occtrl.options import Range
from occtrl.refine.priority_recognition import recognize_priorities, task_rows_along
from occtrl.robots import load
from occtrl.viz.plots import save_figure

from ._domains import SEED
from ._figures import plot_priority_recognition

NAME = "priority_recognition"
DESCRIPTION = "Recover a Talos task hierarchy (hand, CoM, posture) among distractors from joint motion by nullspace residuals"
NAMES = ["feet", "right hand", "left hand", "CoM", "head orientation", "posture"]
TRUE = [1, 3, 5]
DISTRACTORS = [2, 4]


def demonstrate(n_steps: int = 100, dt: float = 0.02) -> dict[str, Any]:
    """Joint displacements (T, nv) of the true hierarchy and the candidates' rows along them."""
    robot = load("talos")
    q0 = robot.q0.copy()
    g = 0.3
    feet = [FrameTask(robot, "left_foot"), FrameTask(robot, "right_foot")]
    rh = FrameTask(robot, "right_hand", mask="position", gain=g)
    lh = FrameTask(robot, "left_hand", mask="position", gain=g)
    com = ComTask(robot, gain=g)
    head = FrameTask(robot, "head", mask="orientation", gain=g)
    posture = PostureTask(robot, gain=0.1)  # rest posture robot.q0
    s = np.linspace(0.0, 1.0, n_steps)
    p_rh = robot.frame_placement(q0, "right_hand").translation
    p_lh = robot.frame_placement(q0, "left_hand").translation
    R_head = robot.frame_placement(q0, "head").rotation
    targets = {
        "rh": p_rh + np.outer(np.sin(np.pi * s), [0.4, -0.3, 0.2]),
        "lh": p_lh + np.outer(np.sin(np.pi * s) ** 2, [0.3, 0.3, -0.1]),
        "com": robot.com(q0) + np.outer(np.sin(2 * np.pi * s), [0.03, 0.02, -0.03]),
        "head": [R_head @ pin.exp3(np.array([0.0, 0.3 * np.sin(np.pi * x), 0.4 * x])) for x in s],
    }
    ik = IK(robot, levels=[feet, [rh], [com], [posture]], mode="nullspace", correct_top_level=False, limits=[])
    q, qs, dqs, out = q0, [], [], 0
    for t in range(n_steps):
        rh.set_target(targets["rh"][t])
        com.set_target(targets["com"][t])
        qs.append(q.copy())
        out += int(not robot.within_limits(q))
        q, info = ik.step(q, dt)
        dqs.append(info.dq.copy())
    qs, dqs = np.array(qs), np.array(dqs)
    cand = [FrameTask(robot, "left_foot"), FrameTask(robot, "right_foot"), rh, lh, com, head, posture]
    A, b = task_rows_along(robot, cand, qs, [None, None, targets["rh"], targets["lh"], targets["com"], targets["head"], None])
    A = [np.concatenate(A[:2], axis=1), *A[2:]]  # the feet are one level
    b = [np.concatenate(b[:2], axis=1), *b[2:]]
    return {"dq": dqs, "A": A, "b": b, "damping": ik.damping, "steps_outside_limits": out, "nv": robot.nv}


def run(
    out_dir: Path,
    n_steps: Annotated[int, Range(10, 2000)] = 100,
    seed: Annotated[int, SEED] = 0,
) -> dict[str, Any]:
    """Recover the task hierarchy of a Talos motion among distractor tasks, at several noise levels.

    Args:
        n_steps: time steps of the demonstrated motion.
        seed: random seed.
    """
    d = demonstrate(n_steps)
    rng = np.random.default_rng(seed)
    scale = np.sqrt(np.mean(d["dq"] ** 2))
    results, metrics = {}, {}
    for noise in (0.0, 0.01, 0.05):
        dq = d["dq"] + noise * scale * rng.standard_normal(d["dq"].shape)
        # ties within 3x the noise floor of a 6-D task (noise^2 m / nv of the motion energy)
        tie_tol = max(1e-9, 3.0 * noise**2 * 6 / d["nv"])
        r = recognize_priorities(dq, d["A"], d["b"], names=NAMES, damping=d["damping"], known=[0],
                                 residual_tol=1e-2, mismatch_tol=0.05, tie_tol=tie_tol)
        results[noise] = r
        key = f"noise{noise:g}"
        metrics[f"{key}_order"] = r.names
        metrics[f"{key}_consistent"] = r.consistent_with(TRUE)
        metrics[f"{key}_ties"] = [[NAMES[k] for k in tl] for tl in r.tied]
        metrics[f"{key}_distractors_rejected"] = all(k in r.rejected for k in DISTRACTORS)
        metrics[f"{key}_final_residual"] = r.residual[-1]
        metrics[f"{key}_mismatch"] = r.mismatch
        metrics[f"{key}_runner_up"] = r.runner_up
    fig = plot_priority_recognition(NAMES, [0, *TRUE], results, known=[0])
    save_figure(fig, out_dir / "priority_recognition.png")
    metrics["steps_outside_limits"] = d["steps_outside_limits"]
    return metrics
