"""Benchmark: prioritised whole-body IK on Talos against pink's weighted QP IK.

Talos (nq 39, free-flyer), both hands on 10 cm circles (y-z plane, one turn), both feet
held, CoM ground projection held, posture (weight 1e-2);
500 steps of dt = 10 ms. Ours: ``IK(mode="strict")`` with three levels
(feet + joint limits > hands + CoM > posture), per solver; pink: ``solve_ik`` with daqp on
the same tasks as weighted costs, joint position and velocity limits. Times are medians
of the per-step wall time (kinematics + solve + integration), same run, BLAS on one thread.

Run: ``PYTHONPATH=$PWD python scripts/bench_ik.py [--steps 500]``
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import _bench  # noqa: E402,F401  (pins BLAS threads before numpy)
import numpy as np  # noqa: E402

import occtrl as oc  # noqa: E402
from occtrl.ik import IK, ComTask, FrameTask, JointPositionLimit, JointVelocityLimit, PostureTask  # noqa: E402

DT = 0.01
RADIUS = 0.10
POSTURE_WEIGHT = 1e-2  # pink examples: PostureTask(cost=1e-1), i.e. weight 1e-2


def circle(p0: np.ndarray, k: int, steps: int, phase: float) -> np.ndarray:
    """Point k of a 10 cm circle in the y-z plane through the hand's start position."""
    w = 2 * np.pi * k / steps
    return p0 + RADIUS * np.array([0.0, phase * np.sin(w), np.cos(w) - 1.0])


def run_ours(robot, steps: int, solver: str, mode: str = "strict",
             **options) -> tuple[list[float], float, float, float]:
    feet = [FrameTask(robot, "left_foot"), FrameTask(robot, "right_foot")]
    hands = [FrameTask(robot, "left_hand", mask="position"), FrameTask(robot, "right_hand", mask="position")]
    com = ComTask(robot, mask=(1, 1, 0))  # ground projection: the robot may crouch
    posture = PostureTask(robot, weight=POSTURE_WEIGHT)
    limits = [JointPositionLimit(robot), JointVelocityLimit(robot)]
    ik = IK(robot, levels=[feet + limits, hands + [com], [posture]], mode=mode, solver=solver, **options)
    q = robot.q0.copy()
    starts = [robot.frame_placement(q, n).translation.copy() for n in ("left_hand", "right_hand")]
    foot0 = robot.frame_placement(q, "left_foot").translation.copy()
    times = []
    feet_step = 0.0
    for k in range(steps):
        targets = [circle(starts[0], k + 1, steps, 1.0), circle(starts[1], k + 1, steps, -1.0)]
        t0 = time.perf_counter()
        for h, p in zip(hands, targets):
            h.set_target(p)
        q_prev = q
        q, info = ik.step(q, DT)
        times.append(time.perf_counter() - t0)
        if k % 10 == 0:  # largest foot motion in one step (sampled: frame_placement costs)
            feet_step = max(feet_step, max(np.linalg.norm(robot.frame_placement(q, f).translation
                                                          - robot.frame_placement(q_prev, f).translation)
                                           for f in ("left_foot", "right_foot")))
    err = max(np.linalg.norm(robot.frame_placement(q, n).translation - p)
              for n, p in zip(("left_hand", "right_hand"), targets))
    drift = np.linalg.norm(robot.frame_placement(q, "left_foot").translation - foot0)
    return times, err, max(drift, feet_step), info.solve_time


def run_pink(robot, steps: int) -> tuple[list[float], float, float]:
    import pink
    from pink.limits import ConfigurationLimit, VelocityLimit
    from pink.tasks import ComTask as PinkCom
    from pink.tasks import FrameTask as PinkFrame
    from pink.tasks import PostureTask as PinkPosture

    model = robot.model
    data = model.createData()
    q = robot.q0.copy()
    conf = pink.Configuration(model, data, q)
    names = {n: robot.frame_name(n) for n in ("left_foot", "right_foot", "left_hand", "right_hand")}
    feet = [PinkFrame(names[n], position_cost=1.0, orientation_cost=1.0) for n in ("left_foot", "right_foot")]
    hands = [PinkFrame(names[n], position_cost=1.0, orientation_cost=0.0) for n in ("left_hand", "right_hand")]
    com = PinkCom(cost=[1.0, 1.0, 0.0])
    posture = PinkPosture(cost=POSTURE_WEIGHT ** 0.5)  # pink squares its costs: same weight as ours
    for t in feet:
        t.set_target_from_configuration(conf)
    com.set_target_from_configuration(conf)
    posture.set_target(robot.q0)
    for t in hands:
        t.set_target_from_configuration(conf)
    limits = [ConfigurationLimit(model), VelocityLimit(model)]
    tasks = [*feet, *hands, com, posture]
    starts = [conf.get_transform_frame_to_world(names[n]).translation.copy() for n in ("left_hand", "right_hand")]
    foot0 = conf.get_transform_frame_to_world(names["left_foot"]).translation.copy()
    times = []
    for k in range(steps):
        targets = [circle(starts[0], k + 1, steps, 1.0), circle(starts[1], k + 1, steps, -1.0)]
        t0 = time.perf_counter()
        for h, p in zip(hands, targets):
            T = h.transform_target_to_world.copy()
            T.translation = p
            h.set_target(T)
        v = pink.solve_ik(conf, tasks, DT, solver="daqp", limits=limits, safety_break=False)
        conf.integrate_inplace(v, DT)
        times.append(time.perf_counter() - t0)
    err = max(np.linalg.norm(conf.get_transform_frame_to_world(names[n]).translation - p)
              for n, p in zip(("left_hand", "right_hand"), targets))
    drift = np.linalg.norm(conf.get_transform_frame_to_world(names["left_foot"]).translation - foot0)
    return times, err, drift


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=500)
    args = ap.parse_args()
    robot = oc.robots.load("talos")
    t_pink, e_pink, d_pink = run_pink(robot, args.steps)
    peer = statistics.median(t_pink)
    rows = []
    cases = [
        ("strict 3 levels, daqp", "daqp", "strict", {}),
        ("strict, daqp, cascade only (no pinning)", "daqp", "strict", {"pin_feasible": False}),
        ("strict, daqp, no top-level projection", "daqp", "strict", {"correct_top_level": False}),
        ("strict 3 levels, DAQP hierarchical", "daqp", "strict", {"hierarchy": "daqp"}),
        ("strict 3 levels, proxqp", "proxqp", "strict", {}),
        ("strict 3 levels, osqp", "osqp", "strict", {}),
        ("weighted (one QP, like pink), daqp", "daqp", "weighted", {}),
    ]
    for label, solver, mode, options in cases:
        t, e, d, _ = run_ours(robot, args.steps, solver, mode, **options)
        rows.append((label, statistics.median(t), peer, f"hand err {1e3 * e:.4f} mm, foot/step {d:.1e} m"))
    t_pink2, _, _ = run_pink(robot, args.steps)  # pink again: load drift on a shared machine
    _bench.table(rows, f"Talos whole-body IK, {args.steps} steps, median step (peer: pink solve_ik + daqp, weighted)")
    print(f"pink: hand err {1e3 * e_pink:.4f} mm, foot drift {d_pink:.1e} m; "
          f"median step {1e3 * peer:.3f} ms (second run {1e3 * statistics.median(t_pink2):.3f} ms)")


if __name__ == "__main__":
    main()
