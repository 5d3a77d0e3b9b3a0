"""Benchmark: strict prioritised IK against pink's weighted QP IK, and how both scale with DoF.

Scenes (same tasks for both, 10 ms steps, BLAS on one thread):

- humanoids (Talos nv 38, Romeo nv 61): both hands on 10 cm circles (y-z plane, one turn),
  both feet held, CoM ground projection held, posture (weight 1e-2). Ours: ``IK(mode="strict")``
  with three levels (feet + joint limits > hands + CoM > posture), the feet held exactly (the
  top level is kept to 1e-6 m at second order and beyond); pink: ``solve_ik`` with daqp on the
  same tasks as weighted costs, joint position and velocity limits.
- arms (planar 7-link arm nv 7, Panda nv 9): the hand on a 10 cm circle, posture (weight
  1e-2); ours two levels (hand + limits > posture), pink the same weighted.

Ours and pink run interleaved, ``--repeats`` times ``--steps`` steps each from the start
pose, so that load changes on a shared machine hit both alike; the times are medians of the
per-step wall time (kinematics + solve + integration) over all repeats.

Run: ``PYTHONPATH=$PWD python scripts/bench_ik.py [--steps 200] [--repeats 5] [--quick]``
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
FEET, HANDS = ("left_foot", "right_foot"), ("left_hand", "right_hand")


def circle(p0: np.ndarray, k: int, steps: int, phase: float, plane: str = "yz") -> np.ndarray:
    """Point k of a 10 cm circle through ``p0`` (y-z plane, or x-y for a planar arm)."""
    w = 2 * np.pi * k / steps
    a, b = phase * np.sin(w), np.cos(w) - 1.0
    return p0 + RADIUS * (np.array([0.0, a, b]) if plane == "yz" else np.array([b, a, 0.0]))


class Scene:
    """A robot and its tasks: which frames are held, which draw circles, in which plane."""

    def __init__(self, name: str, robot, held: tuple[str, ...], hands: tuple[str, ...], com: bool, plane: str, mask=(1, 1, 1)):
        self.name, self.robot, self.held, self.hands, self.com, self.plane, self.mask = name, robot, held, hands, com, plane, mask
        q = robot.q0
        self.starts = [robot.frame_placement(q, h).translation.copy() for h in hands]

    def targets(self, k: int, steps: int) -> list[np.ndarray]:
        return [circle(p, k, steps, (1.0, -1.0)[i % 2], self.plane) for i, p in enumerate(self.starts)]


def scenes(names: list[str]) -> list[Scene]:
    out = []
    for n in names:
        if n == "planar_arm":
            out.append(Scene("planar arm (7 links)", oc.robots.planar_arm(7, length=0.15), (), ("right_hand",), False, "xy", (1, 1, 0)))
        elif n == "panda":
            out.append(Scene("panda", oc.robots.load("panda"), (), ("right_hand",), False, "yz"))
        else:
            out.append(Scene(n, oc.robots.load(n), FEET, HANDS, True, "yz"))
    return out


def make_ours(sc: Scene, solver: str = "daqp", mode: str = "strict", **options):
    r = sc.robot
    held = [FrameTask(r, f) for f in sc.held]
    hands = [FrameTask(r, h, mask=(*sc.mask, 0, 0, 0)) for h in sc.hands]
    mid = hands + ([ComTask(r, mask=(1, 1, 0))] if sc.com else [])
    limits = [JointPositionLimit(r), JointVelocityLimit(r)]
    levels = [held + limits, mid, [PostureTask(r, weight=POSTURE_WEIGHT)]] if held else [mid + limits, [PostureTask(r, weight=POSTURE_WEIGHT)]]
    ik = IK(r, levels=levels, mode=mode, solver=solver, **options)

    def run(steps: int, times: list[float], record: dict) -> None:
        q = r.q0.copy()
        for k in range(steps):
            targets = sc.targets(k + 1, steps)
            t0 = time.perf_counter()
            for h, p in zip(hands, targets):
                h.set_target(p)
            q_prev = q
            q, _ = ik.step(q, DT)
            times.append(time.perf_counter() - t0)
            if k % 10 == 0:  # largest held-frame motion in one step (sampled: frame_placement costs)
                record["held_step"] = max([record.get("held_step", 0.0)] + [np.linalg.norm(r.frame_placement(q, f).translation
                                          - r.frame_placement(q_prev, f).translation) for f in sc.held])  # fmt: skip
        record["hand_err"] = max(np.linalg.norm(np.asarray(sc.mask) * (r.frame_placement(q, h).translation - p)) for h, p in zip(sc.hands, targets))

    return run


def make_pink(sc: Scene):
    import pink
    from pink.limits import ConfigurationLimit, VelocityLimit
    from pink.tasks import ComTask as PinkCom
    from pink.tasks import FrameTask as PinkFrame
    from pink.tasks import PostureTask as PinkPosture

    r = sc.robot
    model = r.model

    def run(steps: int, times: list[float], record: dict) -> None:
        conf = pink.Configuration(model, model.createData(), r.q0.copy())
        names = {n: r.frame_name(n) for n in sc.held + sc.hands}
        held = [PinkFrame(names[n], position_cost=1.0, orientation_cost=1.0) for n in sc.held]
        hands = [PinkFrame(names[n], position_cost=list(map(float, sc.mask)), orientation_cost=0.0) for n in sc.hands]
        extra = [PinkCom(cost=[1.0, 1.0, 0.0])] if sc.com else []
        posture = PinkPosture(cost=POSTURE_WEIGHT**0.5)  # pink squares its costs: same weight as ours
        for t in held + hands + extra:
            t.set_target_from_configuration(conf)
        posture.set_target(r.q0)
        limits = [ConfigurationLimit(model), VelocityLimit(model)]
        tasks = [*held, *hands, *extra, posture]
        for k in range(steps):
            targets = sc.targets(k + 1, steps)
            t0 = time.perf_counter()
            for h, p in zip(hands, targets):
                T = h.transform_target_to_world.copy()
                T.translation = p
                h.set_target(T)
            v = pink.solve_ik(conf, tasks, DT, solver="daqp", limits=limits, safety_break=False)
            conf.integrate_inplace(v, DT)
            times.append(time.perf_counter() - t0)
        q = conf.q
        record["hand_err"] = max(np.linalg.norm(np.asarray(sc.mask) * (r.frame_placement(q, h).translation - p)) for h, p in zip(sc.hands, targets))
        if sc.held:
            record["held_drift"] = max(np.linalg.norm(r.frame_placement(q, f).translation - r.frame_placement(r.q0, f).translation) for f in sc.held)

    return run


def interleaved(runs: list, steps: int, repeats: int) -> list[tuple[float, dict]]:
    """Median step time of each run, the runs alternating ``repeats`` times."""
    times: list[list[float]] = [[] for _ in runs]
    records: list[dict] = [{} for _ in runs]
    for _ in range(repeats):
        for run, t, rec in zip(runs, times, records):
            run(steps, t, rec)
    return [(statistics.median(t), rec) for t, rec in zip(times, records)]


def note(rec: dict) -> str:
    out = f"hand err {1e3 * rec['hand_err']:.3f} mm"
    if "held_step" in rec:
        out += f", held frames move {rec['held_step']:.1e} m/step"
    if "held_drift" in rec:
        out += f", held frames drift {rec['held_drift']:.1e} m"
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="the scaling table only (no Talos variants)")
    args = ap.parse_args()
    all_scenes = scenes(["planar_arm", "panda", "talos", "romeo"])
    rows, peer_talos = [], None
    for sc in all_scenes:
        print(f"{sc.name}: nv {sc.robot.nv} ...", flush=True)
        (ours, rec_o), (peer, rec_p) = interleaved([make_ours(sc), make_pink(sc)], args.steps, args.repeats)
        rows.append((f"{sc.name} (nv {sc.robot.nv}), strict", ours, peer, f"ours: {note(rec_o)}; pink: {note(rec_p)}"))
        if sc.name == "talos":
            peer_talos = peer
    title = f"IK step vs DoF: ours strict (feet held exactly) vs pink solve_ik + daqp (weighted); median of {args.repeats} x {args.steps} steps"
    _bench.table(rows, title + ", interleaved")
    if args.quick:
        return
    talos = next(sc for sc in all_scenes if sc.name == "talos")
    cases = [
        ("strict, daqp, cascade only (no pinned route)", "daqp", "strict", {"pin_feasible": False}),
        ("strict, DAQP's native hierarchy", "daqp", "strict", {"hierarchy": "daqp"}),
        ("strict, proxqp", "proxqp", "strict", {}),
        ("strict, osqp", "osqp", "strict", {}),
        ("strict, no top-level hold", "daqp", "strict", {"correct_top_level": False}),
        ("weighted (one QP, like pink), daqp", "daqp", "weighted", {}),
    ]
    runs = [make_ours(talos, solver, mode, **opt) for _, solver, mode, opt in cases] + [make_pink(talos)]
    res = interleaved(runs, args.steps, max(1, args.repeats // 2))
    peer, _ = res[-1]
    variants = [(label, t, peer, note(rec)) for (label, *_), (t, rec) in zip(cases, res[:-1])]
    _bench.table(variants, f"Talos variants (same scene; peer pink in the same run, {1e3 * peer:.3f} ms; first table {1e3 * peer_talos:.3f} ms)")


if __name__ == "__main__":
    main()
