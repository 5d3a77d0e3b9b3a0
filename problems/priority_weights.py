"""Learning a time-varying soft priority between two conflicting tasks with CMA-ES
(section 4.4, ref. [66]). Planar 3-link arm (default): the tool must reach A by mid-motion,
the wrist must reach B (inconsistent with A) by the end. Talos (``-o robot=talos``, feet held
on top): the right hand must be at A by mid-motion and at B at the end. In both the best
priority of A over B switches from 1 to 0 at mid-motion."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import numpy as np

from occtrl.exceptions import UnknownNameError
from occtrl.ik import IK, FrameTask
from occtrl.options import Choices, Range
from occtrl.refine import CMAES, optimize
from occtrl.refine.priority_weights import ConflictingTasksCost, PriorityProfile
from occtrl.robots import load, planar_arm
from occtrl.viz.plots import save_figure

from ._domains import SEED
from ._figures import plot_priority_weights

NAME = "priority_weights"
DESCRIPTION = "CMA-ES learns an RBF priority profile alpha(t) between two conflicting tasks (planar 3-link arm)"


def make_cost(n_steps: int = 50, n_basis: int = 6, robot: str = "planar") -> ConflictingTasksCost:
    if robot == "planar":
        arm = planar_arm(3)
        a = FrameTask(arm, "tool", mask=(1, 1, 0, 0, 0, 0), gain=0.3)   # tool (x, y)
        b = FrameTask(arm, "link3", mask=(1, 1, 0, 0, 0, 0), gain=0.3)  # wrist (x, y)
        a.set_target(np.array([0.9, 0.6, 0.0]))
        b.set_target(np.array([0.2, 0.8, 0.0]))  # 0.73 m from A's target: links are 0.5 m, they conflict
        ik = IK(arm, levels=[[a], [b]], mode="nullspace", correct_top_level=False)
        q0 = np.array([0.3, 0.6, 0.6])
    elif robot == "talos":
        tal = load("talos")
        q0 = tal.q0.copy()
        p = tal.frame_placement(q0, "right_hand").translation
        feet = [FrameTask(tal, "left_foot"), FrameTask(tal, "right_foot")]
        a = FrameTask(tal, "right_hand", mask="position", gain=0.3)
        b = FrameTask(tal, "right_hand", mask="position", gain=0.3)  # the same hand, another place
        a.set_target(p + np.array([0.3, -0.2, 0.2]))
        b.set_target(p + np.array([0.25, 0.25, -0.1]))
        ik = IK(tal, levels=[feet, [a], [b]], mode="nullspace")
    else:
        raise UnknownNameError("robot", robot, ["planar", "talos"])
    t1 = n_steps // 2
    wa, wb = np.zeros(n_steps), np.zeros(n_steps)
    wa[t1 - 3 : t1 + 1] = 1.0  # A reached around mid-motion (1/m^2)
    wb[-4:] = 1.0  # B reached at the end
    return ConflictingTasksCost(ik, a, b, None, None, wa, wb, q0, 0.05, PriorityProfile(n_basis, n_steps))


def run(
    out_dir: Path,
    updates: Annotated[int, Range(1, 1000)] = 20,
    n_steps: Annotated[int, Range(5, 1000)] = 50,
    seed: Annotated[int, SEED] = 0,
    robot: Annotated[str, Choices(("planar", "talos"), what="robot")] = "planar",
) -> dict[str, Any]:
    """CMA-ES learns the RBF priority profile alpha(t) between two conflicting tasks.

    Args:
        updates: CMA-ES updates.
        n_steps: IK steps of a rollout.
        seed: random seed.
        robot: planar 3-link arm or Talos (feet held).
    """
    cost = make_cost(n_steps, robot=robot)
    K = cost.profile.n_basis
    opt = CMAES(np.zeros(K), 9.0, n_samples=10, random_state=seed)
    res = optimize(opt, cost, updates, executor="serial", progress=False)
    learned = cost.rollout(opt.mean)
    j_learned = cost.cost_of(learned["e_a"], learned["e_b"])
    consts = {f"alpha={v}": cost.rollout(np.full(K, z)) for v, z in (("1", 30.0), ("0.5", 0.0), ("0", -30.0))}
    j_const = {k: cost.cost_of(r["e_a"], r["e_b"]) for k, r in consts.items()}
    t1 = n_steps // 2
    ideal = (np.arange(n_steps) <= t1).astype(float)
    fig = plot_priority_weights(learned, consts, ideal, res.rollouts, res.cost_of_mean, cost.wa, cost.wb)
    fig.suptitle(f"soft priority of task A over task B learned by CMA-ES ({cost.ik.robot.name})", y=1.02)
    save_figure(fig, out_dir / "priority_weights.png")
    np.savez(out_dir / "priority_weights.npz", alpha=learned["alpha"], theta=opt.mean, cost=np.array(res.cost_of_mean))
    a = learned["alpha"]
    best_const = min(j_const.values())
    return {
        "cost_learned": j_learned,
        **{f"cost_{k}": v for k, v in j_const.items()},
        "ratio_to_best_constant": j_learned / best_const,
        "alpha_mean_before_switch": float(a[: t1 - 3].mean()),
        "alpha_mean_after_switch": float(a[t1 + 8 :].mean()),
        "alpha_min_after_switch": float(a[t1:].min()),
        "rollouts": int(res.rollouts[-1]),
        "robot": robot,
    }
