"""Benchmark: strict prioritised IK against pink's weighted QP IK, and how both scale with DoF.

Scenes (same tasks for both, 10 ms steps, BLAS on one thread):

- humanoids (Talos nv 38, Romeo nv 61): both hands on 10 cm circles (y-z plane, one turn),
  both feet held, CoM ground projection held, posture (weight 1e-2). Ours: ``IK(mode="strict")``
  with three levels (feet + joint limits > hands + CoM > posture), the feet held exactly (the
  top level is kept to 1e-6 m at second order and beyond); pink: ``solve_ik`` with daqp on the
  same tasks as weighted costs, joint position and velocity limits.
- arms (planar 7-link arm nv 7, Panda nv 9): the hand on a 10 cm circle, posture (weight
  1e-2); ours two levels (hand + limits > posture), pink the same weighted.

Ours and pink run ``--repeats`` times ``--steps`` steps from the start pose, in two
protocols: passes alternating (each code's caches warm, as in a loop that runs only the IK)
and lockstep (one step of each in turn: load changes hit both alike, caches cold). The times
are medians of the per-step wall time (target update + kinematics + solve + integration)
over all repeats; the notes give the CPU-time ratio of the thread too.

Our step runs two compiled kernels (:mod:`occtrl.ik.frame_rows`, the active-set loop of
:mod:`occtrl.qp.equality_box_qp`); ``OCCTRL_NO_KERNEL=1`` runs their numpy code instead.
``--count`` prints what the interpreter runs per step of ours (lines, calls): a measure of
the Python overhead that the load of the machine does not change.

Run: ``PYTHONPATH=$PWD python scripts/bench_ik.py [--steps 500] [--repeats 3] [--quick] [--count]``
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
    """(reset, step, finish) of our IK on the scene: ``step(k, steps)`` returns its wall time."""
    r = sc.robot
    held = [FrameTask(r, f) for f in sc.held]
    hands = [FrameTask(r, h, mask=(*sc.mask, 0, 0, 0)) for h in sc.hands]
    mid = hands + ([ComTask(r, mask=(1, 1, 0))] if sc.com else [])
    limits = [JointPositionLimit(r), JointVelocityLimit(r)]
    levels = [held + limits, mid, [PostureTask(r, weight=POSTURE_WEIGHT)]] if held else [mid + limits, [PostureTask(r, weight=POSTURE_WEIGHT)]]
    ik = IK(r, levels=levels, mode=mode, solver=solver, **options)
    st: dict = {}

    def reset() -> None:
        st["q"] = r.q0.copy()

    def step(k: int, steps: int, record: dict) -> float:
        q = st["q"]
        targets = sc.targets(k + 1, steps)
        t0, c0 = time.perf_counter(), time.thread_time()
        for h, p in zip(hands, targets):
            h.set_target(p)
        q_next, _ = ik.step(q, DT)
        dt = (time.perf_counter() - t0, time.thread_time() - c0)
        st["q"] = q_next
        if k % 10 == 0:  # largest held-frame motion in one step (sampled: frame_placement costs)
            record["held_step"] = max([record.get("held_step", 0.0)] + [np.linalg.norm(r.frame_placement(q_next, f).translation
                                      - r.frame_placement(q, f).translation) for f in sc.held])  # fmt: skip
        if k == steps - 1:
            record["hand_err"] = max(np.linalg.norm(np.asarray(sc.mask) * (r.frame_placement(q_next, h).translation - p))
                                     for h, p in zip(sc.hands, targets))  # fmt: skip
        return dt

    return reset, step


def make_pink(sc: Scene):
    """(reset, step) of pink's ``solve_ik`` on the same scene."""
    import pink
    from pink.limits import ConfigurationLimit, VelocityLimit
    from pink.tasks import ComTask as PinkCom
    from pink.tasks import FrameTask as PinkFrame
    from pink.tasks import PostureTask as PinkPosture

    r = sc.robot
    model = r.model
    st: dict = {}

    def reset() -> None:
        conf = pink.Configuration(model, model.createData(), r.q0.copy())
        names = {n: r.frame_name(n) for n in sc.held + sc.hands}
        held = [PinkFrame(names[n], position_cost=1.0, orientation_cost=1.0) for n in sc.held]
        hands = [PinkFrame(names[n], position_cost=list(map(float, sc.mask)), orientation_cost=0.0) for n in sc.hands]
        extra = [PinkCom(cost=[1.0, 1.0, 0.0])] if sc.com else []
        posture = PinkPosture(cost=POSTURE_WEIGHT**0.5)  # pink squares its costs: same weight as ours
        for t in held + hands + extra:
            t.set_target_from_configuration(conf)
        posture.set_target(r.q0)
        st.update(conf=conf, hands=hands, tasks=[*held, *hands, *extra, posture], limits=[ConfigurationLimit(model), VelocityLimit(model)])

    def step(k: int, steps: int, record: dict) -> float:
        conf, hands = st["conf"], st["hands"]
        targets = sc.targets(k + 1, steps)
        t0, c0 = time.perf_counter(), time.thread_time()
        for h, p in zip(hands, targets):
            T = h.transform_target_to_world.copy()
            T.translation = p
            h.set_target(T)
        v = pink.solve_ik(conf, st["tasks"], DT, solver="daqp", limits=st["limits"], safety_break=False)
        conf.integrate_inplace(v, DT)
        dt = (time.perf_counter() - t0, time.thread_time() - c0)
        if k == steps - 1:
            q = conf.q
            record["hand_err"] = max(np.linalg.norm(np.asarray(sc.mask) * (r.frame_placement(q, h).translation - p)) for h, p in zip(sc.hands, targets))
            if sc.held:
                record["held_drift"] = max(np.linalg.norm(r.frame_placement(q, f).translation - r.frame_placement(r.q0, f).translation) for f in sc.held)
        return dt

    return reset, step


def interleaved(runs: list, steps: int, repeats: int, lockstep: bool) -> list[tuple[float, float, dict]]:
    """Median wall and CPU (thread) time per step of each run over ``repeats`` passes from the
    start. ``lockstep``: the runs advance one step each in turn (load changes hit them alike,
    and each step finds its caches cold: the other run ran in between); else each run does
    its whole pass, the runs alternating pass by pass (caches warm, as in a loop that only
    runs the IK)."""
    times: list[list[tuple[float, float]]] = [[] for _ in runs]
    records: list[dict] = [{} for _ in runs]
    for _ in range(repeats):
        if lockstep:
            for reset, _ in runs:
                reset()
            for k in range(steps):
                for (_, step), t, rec in zip(runs, times, records):
                    t.append(step(k, steps, rec))
        else:
            for (reset, step), t, rec in zip(runs, times, records):
                reset()
                for k in range(steps):
                    t.append(step(k, steps, rec))
    return [(statistics.median(w for w, _ in t), statistics.median(c for _, c in t), rec) for t, rec in zip(times, records)]


def work_per_step(sc: Scene, steps: int = 500, n: int = 20) -> str:
    """What the interpreter executes in one of our ``IK.step`` calls on the scene (load-free):
    Python lines, Python calls and C-function calls (numpy's ufuncs and Pinocchio's
    functions are neither), averaged over ``n`` steps of a warmed-up run."""
    reset, step = make_ours(sc)
    reset()
    rec: dict = {}
    for k in range(50):
        step(k, steps, rec)
    counts = {"lines": 0, "calls": 0, "c_calls": 0}

    def trace(frame, event, arg):
        if event == "line":
            counts["lines"] += 1
        return trace

    def profile(frame, event, arg):
        if event in ("call", "c_call"):
            counts["calls" if event == "call" else "c_calls"] += 1

    original = IK.step

    def counted(self, q, dt, hook=None):
        hook_set, hook_fn = hook
        hook_set(hook_fn)
        try:
            return original(self, q, dt)
        finally:
            hook_set(None)

    for i, hook in enumerate(((sys.settrace, trace), (sys.setprofile, profile))):
        IK.step = lambda self, q, dt, hook=hook: counted(self, q, dt, hook)
        try:
            for k in range(50 + i * n, 50 + (i + 1) * n):  # the motion continues
                step(k, steps, rec)
        finally:
            IK.step = original
    return f"{counts['lines'] / n:.0f} Python lines, {counts['calls'] / n:.0f} Python calls, {counts['c_calls'] / n:.0f} C-function calls"


def note(rec: dict) -> str:
    out = f"hand err {1e3 * rec['hand_err']:.3f} mm"
    if "held_step" in rec:
        out += f", held frames move {rec['held_step']:.1e} m/step"
    if "held_drift" in rec:
        out += f", held frames drift {rec['held_drift']:.1e} m"
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="the scaling table only (no Talos variants)")
    ap.add_argument("--count", action="store_true", help="also count what the interpreter runs per step of ours (lines, calls)")
    args = ap.parse_args()
    all_scenes = scenes(["planar_arm", "panda", "talos", "romeo"])
    tables: dict[str, list] = {"passes": [], "lockstep": []}
    peer_talos = None
    for sc in all_scenes:
        print(f"{sc.name}: nv {sc.robot.nv} ...", flush=True)
        for protocol, lock in (("passes", False), ("lockstep", True)):
            (ours, ours_cpu, rec_o), (peer, peer_cpu, rec_p) = interleaved([make_ours(sc), make_pink(sc)], args.steps, args.repeats, lock)
            tables[protocol].append((f"{sc.name} (nv {sc.robot.nv}), strict", ours, peer,
                                     f"CPU {ours_cpu / peer_cpu:.2f}; ours: {note(rec_o)}; pink: {note(rec_p)}"))  # fmt: skip
            if sc.name == "talos" and not lock:
                peer_talos = peer
    title = f"IK step vs DoF: ours strict (feet held exactly) vs pink solve_ik + daqp (weighted); median of {args.repeats} x {args.steps} steps"
    _bench.table(tables["passes"], title + "; passes alternating (warm caches), wall time, CPU-time ratio in the note")
    _bench.table(tables["lockstep"], "the same in lockstep (one step of each in turn: cold caches, load hits both alike)")
    if not args.quick:
        talos_variants(next(sc for sc in all_scenes if sc.name == "talos"), args, peer_talos)
    if args.count:  # last: code run under a trace hook stays slower afterwards (CPython 3.11)
        for sc in all_scenes:
            print(f"{sc.name}: per IK.step {work_per_step(sc)}", flush=True)


def talos_variants(talos: Scene, args, peer_talos: float) -> None:
    """Our strict step on Talos with each route or solver switched, against pink in the same run."""
    cases = [
        ("strict, daqp, cascade only (no pinned route)", "daqp", "strict", {"pin_feasible": False}),
        ("strict, daqp only (no EqualityBoxQP)", "daqp", "strict", {"box_first": False}),
        ("strict, DAQP's native hierarchy", "daqp", "strict", {"hierarchy": "daqp"}),
        ("strict, proxqp only (no EqualityBoxQP)", "proxqp", "strict", {"box_first": False}),
        ("strict, osqp only (no EqualityBoxQP)", "osqp", "strict", {"box_first": False}),
        ("strict, no top-level hold", "daqp", "strict", {"correct_top_level": False}),
        ("weighted (one QP, like pink), daqp", "daqp", "weighted", {}),
    ]
    runs = [make_ours(talos, solver, mode, **opt) for _, solver, mode, opt in cases] + [make_pink(talos)]
    res = interleaved(runs, args.steps, max(1, args.repeats // 2), lockstep=False)
    peer = res[-1][0]
    variants = [(label, t, peer, note(rec)) for (label, *_), (t, _, rec) in zip(cases, res[:-1])]
    _bench.table(variants, f"Talos variants (same scene, passes alternating with pink: {1e3 * peer:.3f} ms; first table {1e3 * peer_talos:.3f} ms)")


if __name__ == "__main__":
    main()
