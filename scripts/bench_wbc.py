"""Benchmark: whole-body inverse dynamics on Talos, and balance on the physical plant
(Talos on MuJoCo, 1 kHz) under the push protocol.

1. The WBC step (``occtrl.inverse_dynamics.InverseDynamics``: both soles in rigid contact,
   levels [CoM, torso orientation] > [right hand position] > [posture]) replayed on the
   states of a MuJoCo run (standing, the hand on a 5 cm circle, a 30 N·s torso push at
   0.5 s: steps where the cones bind and the QPs answer), per formulation and route;
   CPU time per step (``time.thread_time``: what the step costs on a core of its own) and
   wall time, medians over the steps of each of ``--repeat`` interleaved replays, then the
   median over replays; the 1 ms budget of a 1 kHz loop is the reference.
2. The loop ``occtrl.sim.run`` (sim 1 kHz + WBC 1 kHz) against the same loop with
   ``StandingPD`` (interleaved repeats): realtime factor = simulated s / wall s, and
   simulated s / CPU s.
3. The push protocol below (``--push``).

Every controller of the push protocol is measured on the same ``occtrl.sim.MujocoPlant`` with the same
``occtrl.sim.PushProtocol`` (torso push, +x, 0.1 s, after 0.5 s standing, 2.5 s to recover;
impulses 10, 20, ... N·s until a fall, then bisection to 1 N·s):

- ``StandingPD``: joint PD about half_sitting + static torques (the plant's reference
  controller; no balance strategy) — ours, in this environment;
- Crocoddyl whole-body MPC (two 6D contacts, wrench cones, CoM and posture costs, N = 100 x
  10 ms, FDDP warm-started, 1 iteration per step) — the peer, in its own virtual
  environment (``scripts/peers/make_crocoddyl_venv.sh``), run as a subprocess of this
  script (``scripts/peers/crocoddyl_balance.py``) on this checkout's plant. Its MPC step is
  far slower than 10 ms here, so its simulation is paused while it computes;
- balance MPC + WBC (ours, ``occtrl.loops.MPCBalance``): ``occtrl.control.BalanceMPC`` (LIPM
  plus flywheel, CoP in the support polygon, capture constraint, 1.6 s horizon, replanned at
  100 Hz from the measured CoM, momentum and torso angle) feeding the CoM and centroidal
  momentum tasks of ``occtrl.inverse_dynamics.InverseDynamics`` (1 kHz, ``[CoM, momentum] >
  [torso, posture]``) — the whole loop sim 1 kHz + WBC 1 kHz + MPC 100 Hz in Python, its
  realtime factor measured with the controller's time included;
- CoM PD + WBC (ours, the baseline to beat, ``occtrl.loops.ComPDBalance``): the same WBC,
  its CoM task at the standing CoM, the momentum damped to zero (the problem
  ``balance_push_talos``'s settings).

Both balance controllers' CoM gains come from the same grid (``--tune``: stiffness 30, 100,
200, 400 1/s², critically damped; the MPC's weights fixed): without ``--tune`` the problem
``balance_push_talos``'s defaults (each one's best on that grid) are run.

``--loops``: realtime factors of the tracking loops of :mod:`occtrl.loops` on the problems'
own settings (simulated seconds per wall-clock second, controller included; median of
repeats), against the bare plant loop (``StandingPD`` on the same MuJoCo plant: the
ceiling of a Python loop at 1 kHz) in the same run:

- physical, learned impedance: ``hsmm_wbc_talos``'s drawing (LQT gains -> inverse
  dynamics [CoM, torso] > [hand] > [posture] at 1 kHz -> MuJoCo), unpushed;
- physical, MPC: ``mpc_bimanual_talos`` on MuJoCo (MPC at 50 Hz -> inverse dynamics at 1 kHz);
- kinematic: ``hsmm_lqt_talos``'s strict-IK tracking (one IK step per LQT step).

``--loops`` reports both realtime factors: simulated s per wall s and per process CPU s (the
loop on a core of its own: what the load does not change). ``--breakdown``: the CPU time
per plant step of those loops and of the balance loop (MPC 100 Hz + WBC, a 20 N·s push), by
piece (WBC step and its hierarchy solve, policy / MPC, plant step, recorded sole wrenches,
the rest), measured by wrapping the methods with ``time.thread_time``.

Run: ``PYTHONPATH=$PWD python scripts/bench_wbc.py [--repeat 5] [--push] [--peer-python PATH] [--skip-peer] [--tune] [--loops | --loops-only | --breakdown]``
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import argparse  # noqa: E402
import json  # noqa: E402
import os  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import time  # noqa: E402

import _bench  # noqa: E402,F401  (pins BLAS threads before numpy)
import numpy as np  # noqa: E402

import occtrl as oc  # noqa: E402
from occtrl.ik import ComTask, FrameTask, PostureTask  # noqa: E402
from occtrl.inverse_dynamics import AccelerationTask, InverseDynamics, SoleContact  # noqa: E402
from occtrl.loops import ComPDBalance, MPCBalance  # noqa: E402
from occtrl.sim import MujocoPlant, Push, PushProtocol, StandingPD, run  # noqa: E402
from problems.balance_push_talos import FLYWHEEL, MPC_DT  # noqa: E402
from problems.balance_push_talos import run as balance_problem  # noqa: E402

#: CoM-task stiffness grid of --tune (1/s^2), the same for the MPC and the baseline
GRID = (30.0, 100.0, 200.0, 400.0)

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_PEER = Path(os.environ.get("OCCTRL_PEERS", Path.home() / ".cache" / "occtrl" / "peers")) / "crocoddyl" / "bin" / "python"


def wbc_stack(plant: MujocoPlant, **options) -> tuple[InverseDynamics, AccelerationTask]:
    """Both soles, [CoM, torso orientation] > [right hand position] > [posture]; the hand task."""
    robot = plant.robot
    soles = [SoleContact.from_sole(s, friction=0.5) for s in plant.plant_model.soles]
    com = AccelerationTask(ComTask(robot), stiffness=100.0)
    torso = AccelerationTask(FrameTask(robot, "torso_2_link", mask="orientation"), stiffness=100.0)
    hand = AccelerationTask(FrameTask(robot, "right_hand", mask="position"), stiffness=400.0)
    posture = AccelerationTask(PostureTask(robot, plant.q0), stiffness=100.0)
    return InverseDynamics(robot, soles, [[com, torso], [hand], [posture]], **options), hand


def hand_circle(plant: MujocoPlant, hand: AccelerationTask, radius: float = 0.05, hz: float = 0.5):
    """``before(t)``: the hand's reference on a circle in the y-z plane from where it is."""
    p0 = plant.robot.frame_placement(plant.q0, "right_hand").translation.copy()
    w = 2 * np.pi * hz

    def before(t: float) -> None:
        c, s = np.cos(w * t), np.sin(w * t)
        hand.set_reference(p0 + radius * np.array([0.0, c - 1.0, s]), radius * w * np.array([0.0, -s, c]), -radius * w * w * np.array([0.0, c, s]))

    return before


def recorded_states(plant: MujocoPlant, duration: float, impulse: float) -> tuple[np.ndarray, np.ndarray]:
    """(t, x) of a run: hand circle, a torso push of ``impulse`` N·s at 0.5 s."""
    plant.reset()
    wbc, hand = wbc_stack(plant)
    before = hand_circle(plant, hand)

    def ctrl(t, x):
        before(t)
        return wbc(t, x)

    tr = run(plant, ctrl, duration, [Push("torso", [impulse, 0.0, 0.0], 0.1, 0.5)])
    if tr.fell:
        raise SystemExit(f"bench_wbc: the recording run fell ({tr.fall_reason})")
    return tr.t, np.hstack([tr.q, tr.v])


def replay(plant: MujocoPlant, options: dict, t: np.ndarray, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Per-step CPU and wall seconds of a fresh WBC stepping through the recorded states,
    and each step's route."""
    wbc, hand = wbc_stack(plant, **options)
    before = hand_circle(plant, hand)
    cpu, wall, routes = np.empty(len(t)), np.empty(len(t)), []
    for k, (tk, x) in enumerate(zip(t, X)):
        before(tk)
        c0, w0 = time.thread_time(), time.perf_counter()
        wbc(tk, x)
        cpu[k], wall[k] = time.thread_time() - c0, time.perf_counter() - w0
        routes.append(wbc.info.route)
    return cpu, wall, routes


VARIANTS = {
    "default: closed form, QPs on z": {},
    "QPs only, on z (nullspace, 32 variables)": {"fast_path": False},
    "QPs only, on (v, f)": {"formulation": "reduced", "fast_path": False},
    "QPs only, on (v, f, tau)": {"formulation": "full", "fast_path": False},
    "closed form, QPs on (v, f)": {"formulation": "reduced"},
}


def step_table(plant: MujocoPlant, repeat: int) -> dict:
    t, X = recorded_states(plant, 1.5, 30.0)
    per = {name: {"cpu": [], "wall": [], "p90": [], "by_route": {}} for name in VARIANTS}
    for r in range(repeat):
        for name, options in VARIANTS.items():
            cpu, wall, routes = replay(plant, options, t, X)
            p = per[name]
            p["cpu"].append(np.median(cpu))
            p["wall"].append(np.median(wall))
            p["p90"].append(np.percentile(cpu, 90))
            routes = np.array(routes)
            for route in np.unique(routes):
                p["by_route"].setdefault(str(route), []).append((int(np.sum(routes == route)), float(np.median(cpu[routes == route]))))
        print(f"  replay {r + 1}/{repeat}", file=sys.stderr, flush=True)
    print(f"\nWBC step on Talos (2 soles, 3 levels: [CoM, torso] > [hand] > [posture]), {len(t)} recorded states "
          f"(0.5 s standing, then a 30 N·s push), median of {repeat} replays; budget 1 ms (1 kHz)")  # fmt: skip
    print(f"{'variant':42s} {'CPU [ms]':>9s} {'p90 CPU':>8s} {'wall [ms]':>10s} {'CPU/budget':>11s}  steps x median CPU [ms] per route")
    out = {}
    for name, p in per.items():
        cpu, wall, p90 = statistics.median(p["cpu"]), statistics.median(p["wall"]), statistics.median(p["p90"])
        routes = {k: (v[-1][0], 1e3 * statistics.median(c for _, c in v)) for k, v in p["by_route"].items()}
        note = ", ".join(f"{k} {n} x {c:.3f}" for k, (n, c) in sorted(routes.items(), key=lambda kv: -kv[1][0]))
        print(f"{name:42s} {1e3 * cpu:9.3f} {1e3 * p90:8.3f} {1e3 * wall:10.3f} {cpu / 1e-3:11.2f}  {note}")
        by_route = {k: {"steps": n, "cpu_ms": c} for k, (n, c) in routes.items()}
        out[name] = {"cpu_ms": 1e3 * cpu, "p90_cpu_ms": 1e3 * p90, "wall_ms": 1e3 * wall, "routes": by_route}
    return out


def loop_table(plant: MujocoPlant, repeat: int, duration: float = 2.0) -> dict:
    """Realtime factors of run(plant, WBC) and run(plant, StandingPD), interleaved."""
    res = {"wbc": {"wall": [], "cpu": []}, "pd": {"wall": [], "cpu": []}}
    for _ in range(repeat):
        for name in ("wbc", "pd"):
            plant.reset()
            if name == "wbc":
                wbc, hand = wbc_stack(plant)
                before = hand_circle(plant, hand)

                def ctrl(t, x, wbc=wbc, before=before):
                    before(t)
                    return wbc(t, x)
            else:
                ctrl = StandingPD(plant.robot)
            c0, w0 = time.process_time(), time.perf_counter()
            tr = run(plant, ctrl, duration)
            cpu, wall = time.process_time() - c0, time.perf_counter() - w0
            assert not tr.fell, tr.fall_reason
            res[name]["wall"].append(duration / wall)
            res[name]["cpu"].append(duration / cpu)
    print(f"\nloop sim 1 kHz + controller 1 kHz on Talos, {duration} s simulated, median of {repeat} interleaved runs")
    print(f"{'controller':40s} {'RTF (wall)':>11s} {'RTF (CPU)':>10s}")
    out = {}
    for name, label in (("wbc", "WBC (hand circle)"), ("pd", "StandingPD (plant's reference)")):
        w, c = statistics.median(res[name]["wall"]), statistics.median(res[name]["cpu"])
        print(f"{label:40s} {w:11.3f} {c:10.3f}")
        out[name] = {"realtime_factor": w, "realtime_factor_cpu": c}
    print(f"{'ratio WBC / PD':40s} {out['wbc']['realtime_factor'] / out['pd']['realtime_factor']:11.3f} "
          f"{out['wbc']['realtime_factor_cpu'] / out['pd']['realtime_factor_cpu']:10.3f}")  # fmt: skip
    return out


def ours_pd(robot: str, protocol: PushProtocol) -> dict:
    plant = MujocoPlant(robot)
    pd = StandingPD(plant.robot)
    rtf = []

    def recovers(impulse: float) -> bool:
        tr = protocol.trial(plant, pd, impulse)
        rtf.append(tr.realtime_factor)
        return not tr.fell

    best, trials = protocol.largest_recovered(recovers, progress=True)
    plant.reset()
    com0 = plant.com()
    standing = run(plant, pd, 5.0, record_every=10)
    drift = float(((plant.com() - com0)[:2] ** 2).sum() ** 0.5)
    return {"largest_impulse_Ns": best, "trials": trials, "realtime_factor_median": statistics.median(rtf),
            "standing_drift_m": drift, "fell_standing": standing.fell}  # fmt: skip


def problem_default(name: str) -> float:
    """A default of the problem's run() (the tuned gains, the momentum task's rate)."""
    import inspect

    return float(inspect.signature(balance_problem).parameters[name].default)


def ours_balance(kind: str, stiffness: float, protocol: PushProtocol) -> dict:
    """Push search of the MPC + WBC (``kind="mpc"``) or the CoM PD + WBC (``"pd"``)."""
    plant = MujocoPlant("talos")
    rtf, mpc_steps, wbc_steps, ratio = [], [], [], 0.0

    kd = problem_default("momentum_damping")  # the problem's WBC: [CoM, momentum] > [torso, posture]

    def make():
        if kind == "pd":
            return ComPDBalance(plant, stiffness, momentum_damping=kd)
        return MPCBalance(plant, stiffness, momentum_damping=kd, flywheel=True, dt=MPC_DT, **FLYWHEEL)

    def recovers(impulse: float) -> bool:
        nonlocal ratio
        ctrl = make()
        tr = protocol.trial(plant, ctrl, impulse)
        rtf.append(tr.realtime_factor)
        report = ctrl.report()
        ratio = max(ratio, report["torque_ratio_max"])
        wbc_steps.append(report["wbc_step_ms_mean"])
        mpc_steps.extend(1e3 * r[5] for r in getattr(ctrl, "log", ()))
        return not tr.fell

    best, trials = protocol.largest_recovered(recovers, progress=True)
    plant.reset()
    com0 = plant.com()
    standing = run(plant, make(), 5.0, record_every=10)
    out = {"largest_impulse_Ns": best, "trials": trials, "realtime_factor_median": statistics.median(rtf), "stiffness": stiffness,
           "standing_drift_m": float(((plant.com() - com0)[:2] ** 2).sum() ** 0.5), "fell_standing": standing.fell,
           "standing_realtime_factor": standing.realtime_factor, "torque_ratio_max": ratio,
           "wbc_step_ms_median_of_trial_means": statistics.median(wbc_steps)}  # fmt: skip
    if mpc_steps:
        out["mpc_step_ms_median"] = statistics.median(mpc_steps)
    return out


def peer(python: Path, robot: str, protocol: PushProtocol, timeout: float) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT), OCCTRL_ROBOTS_DIR=str(oc.robots.robots_dir()), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    cmd = [str(python), str(ROOT / "scripts" / "peers" / "crocoddyl_balance.py"), "--robot", robot,
           "--step", str(protocol.step), "--resolution", str(protocol.resolution), "--max-impulse", str(protocol.max_impulse)]  # fmt: skip
    done = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, text=True, timeout=timeout, check=False)
    if done.returncode != 0:
        raise SystemExit(f"bench_wbc: the Crocoddyl peer failed with status {done.returncode}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def _problem(name: str):
    from occtrl import catalog

    return catalog.get(name).module


def _timed(fn):
    """``fn()``'s value, and the process CPU seconds and wall seconds it took."""
    c0, w0 = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.process_time() - c0, time.perf_counter() - w0


def loops_rtf(repeats: int, duration: float) -> list[tuple[str, dict]]:
    """Realtime factors of the loops (see the module docstring), median of ``repeats``:
    simulated seconds per wall second (``rtf``) and per process CPU second (``rtf_cpu``:
    what the loop costs on a core of its own, less sensitive to the load)."""
    import tempfile

    import numpy as np

    rows = []
    plant = MujocoPlant("talos")
    pd = StandingPD(plant.robot)
    bare, bare_cpu = [], []
    for _ in range(repeats):
        plant.reset()
        tr, cpu, _ = _timed(lambda: run(plant, pd, duration))
        bare.append(tr.realtime_factor)
        bare_cpu.append(plant.t / cpu)
    rows.append(("bare plant loop (StandingPD, peer)", {"rtf": bare, "rtf_cpu": bare_cpu, "step_ms": float("nan")}))

    w = _problem("hsmm_wbc_talos")
    m = w._model(7, 200, 5, 0, 1e-4, "position", 1.0)
    c = w._controller(plant, m, 100.0, 1.5, 0.3)
    rtf, rtf_cpu, step = [], [], []
    for _ in range(repeats):
        plant.reset()
        (r, _), cpu, _ = _timed(lambda: c.loop.run(c.policy, c.t_plan + duration))
        rtf.append(r.realtime_factor)
        rtf_cpu.append(plant.t / cpu)
        step.append(1e3 * float(np.nanmedian(r.step_times)))
    rows.append(("physical: learned impedance (hsmm_wbc_talos)", {"rtf": rtf, "rtf_cpu": rtf_cpu, "step_ms": statistics.median(step)}))

    b = _problem("mpc_bimanual_talos")
    rtf, rtf_cpu = [], []
    loop_run = b._physical

    def physical(*args, **kwargs):  # the loop alone: the CPU time of the physical run, MPC included
        out, cpu, _ = _timed(lambda: loop_run(*args, **kwargs))
        rtf_cpu.append(len(out.run.t) * out.run.trajectory.dt / cpu)
        return out

    b._physical = physical
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for _ in range(repeats):
                rtf.append(b.run(Path(tmp), html=False, compare_unpushed=False)["realtime_factor"])
    finally:
        b._physical = loop_run
    rows.append(("physical: MPC 50 Hz + WBC (mpc_bimanual_talos)", {"rtf": rtf, "rtf_cpu": rtf_cpu, "step_ms": float("nan")}))

    k = _problem("hsmm_lqt_talos")
    p = k._plan(7, 200, 5, 0, 1e-3, {})
    rtf, rtf_cpu, step = [], [], []
    for _ in range(repeats):
        times: dict = {}
        tracked, cpu, _ = _timed(lambda: k._track(p.sol.x[:, :2], p.extent, 50, p.dt, times))
        rtf.append(len(tracked.targets) * p.dt / times["ik_s"])
        rtf_cpu.append(len(tracked.targets) * p.dt / cpu)
        step.append(1e3 * float(np.median(tracked.step_times)))
    rows.append(("kinematic: strict IK (hsmm_lqt_talos)", {"rtf": rtf, "rtf_cpu": rtf_cpu, "step_ms": statistics.median(step)}))
    return rows


class _Meter:
    """CPU seconds (``time.thread_time``) spent in methods of classes, wrapped for a run
    and restored after (``with``): the per-step breakdown of ``--breakdown``."""

    def __init__(self, parts: list[tuple[type, str, str]]) -> None:
        self.parts, self.seconds = parts, {label: 0.0 for _, _, label in parts}
        self._saved: list[tuple[type, str, object]] = []

    def _wrap(self, cls: type, name: str, label: str) -> None:
        f = getattr(cls, name)
        self._saved.append((cls, name, f))

        def timed(*args, **kwargs):
            c0 = time.thread_time()
            try:
                return f(*args, **kwargs)
            finally:
                self.seconds[label] += time.thread_time() - c0

        setattr(cls, name, timed)

    def __enter__(self) -> _Meter:
        for cls, name, label in self.parts:
            self._wrap(cls, name, label)
        return self

    def __exit__(self, *exc) -> None:
        for cls, name, f in reversed(self._saved):
            setattr(cls, name, f)


def breakdown(duration: float) -> dict:
    """CPU time per plant step of each loop, by piece (``_Meter``; the run after a warm-up)."""
    import tempfile

    from occtrl.loops import MPCPolicy, PolicySequence

    common = [(InverseDynamics, "step", "WBC step"), (InverseDynamics, "_solve", "  of which the hierarchy (assemble + closed form / QPs)"),
              (MujocoPlant, "step", "plant.step (mj_step, clamps, fall check)"), (MujocoPlant, "sole_wrenches", "plant.sole_wrenches (recorded)")]  # fmt: skip
    plant = MujocoPlant("talos")
    w = _problem("hsmm_wbc_talos")
    c = w._controller(plant, w._model(7, 200, 5, 0, 1e-4, "position", 1.0), 100.0, 1.5, 0.3)
    b = _problem("mpc_bimanual_talos")
    kd = problem_default("momentum_damping")

    def hsmm():  # (steps, CPU s, wall s) of the loop alone
        plant.reset()
        (r, _), cpu, wall = _timed(lambda: c.loop.run(c.policy, c.t_plan + duration))
        return len(r.t), cpu, wall

    def mpc():
        timed, loop_run = [], b._physical

        def physical(*args, **kwargs):
            out, cpu, wall = _timed(lambda: loop_run(*args, **kwargs))
            timed.append((len(out.run.t), cpu, wall))
            return out

        b._physical = physical
        try:
            with tempfile.TemporaryDirectory() as tmp:
                b.run(Path(tmp), html=False, compare_unpushed=False)
        finally:
            b._physical = loop_run
        return timed[-1]

    def balance():
        plant.reset()
        ctrl = MPCBalance(plant, problem_default("mpc_stiffness"), momentum_damping=kd, flywheel=True, dt=MPC_DT, **FLYWHEEL)
        tr, cpu, wall = _timed(lambda: run(plant, ctrl, duration, [Push("torso", [20.0, 0.0, 0.0], 0.1, 0.5)]))
        return len(tr.t), cpu, wall

    loops = {"physical: learned impedance (hsmm_wbc_talos)": (hsmm, [(PolicySequence, "__call__", "policy (replans)")]),
             "physical: MPC 50 Hz + WBC (mpc_bimanual_talos)": (mpc, [(MPCPolicy, "__call__", "policy (MPC replans)")]),
             "balance: MPC 100 Hz + WBC, 20 N·s push": (balance, [(MPCBalance, "set_references", "MPC + references (set_references)")])}  # fmt: skip
    out = {}
    for name, (fn, extra) in loops.items():
        fn()  # warm-up: imports, caches
        with _Meter(extra + common) as meter:
            n, cpu, wall = fn()
        parts = {k: 1e3 * v / n for k, v in meter.seconds.items()}
        parts["rest (glue, logging, state read, recording)"] = 1e3 * cpu / n - sum(v for k, v in parts.items() if not k.startswith("  "))
        out[name] = {"steps": n, "cpu_ms_per_step": 1e3 * cpu / n, "rtf_cpu": n * plant.dt / cpu, "rtf": n * plant.dt / wall, "parts_ms": parts}
    return out


def print_breakdown(rows: dict) -> None:
    print(f"\nCPU per plant step of the loops, by piece (thread time; load {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs)")
    for name, r in rows.items():
        print(f"{name}: {r['steps']} steps, {r['cpu_ms_per_step']:.3f} ms/step, RTF (CPU) {r['rtf_cpu']:.3f}, RTF (wall) {r['rtf']:.3f}")
        for part, ms in r["parts_ms"].items():
            print(f"    {part:58s} {ms:7.3f} ms")


def print_loops(rows: list[tuple[str, dict]]) -> None:
    peer = statistics.median(rows[0][1]["rtf"])
    print(f"\nrealtime factor of the loops (BLAS 1 thread, median of {len(rows[0][1]['rtf'])}; load {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs)")
    print(f"{'loop':48s} {'RTF':>7s} {'min':>7s} {'max':>7s} {'RTF (CPU)':>10s} {'WBC/IK step [ms]':>17s} {'RTF / bare loop':>16s}")
    for name, r in rows:
        med = statistics.median(r["rtf"])
        print(f"{name:48s} {med:7.3f} {min(r['rtf']):7.3f} {max(r['rtf']):7.3f} {statistics.median(r['rtf_cpu']):10.3f} "
              f"{r['step_ms']:17.3f} {med / peer:16.3f}")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="talos")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--push", action="store_true", help="also the push protocol (PD, our WBC, the Crocoddyl peer)")
    parser.add_argument("--peer-python", type=Path, default=DEFAULT_PEER)
    parser.add_argument("--skip-peer", action="store_true")
    parser.add_argument("--peer-timeout", type=float, default=5400.0, help="seconds")
    parser.add_argument("--tune", action="store_true", help=f"search both balance controllers over the CoM stiffness grid {GRID}")
    parser.add_argument("--loops", action="store_true", help="also measure the realtime factors of the tracking loops")
    parser.add_argument("--loops-only", action="store_true", help="only the tracking loops")
    parser.add_argument("--duration", type=float, default=2.0, help="simulated seconds per loop measurement")
    parser.add_argument("--breakdown", action="store_true", help="only the CPU time per plant step of the loops, by piece")
    args = parser.parse_args()
    if args.breakdown:
        rows = breakdown(args.duration)
        print_breakdown(rows)
        print("\n" + json.dumps(rows))
        return
    if args.loops or args.loops_only:
        loops = loops_rtf(args.repeat, args.duration)
        print_loops(loops)
        if args.loops_only:
            print("\n" + json.dumps({name: r for name, r in loops}))
            return
    plant = MujocoPlant(args.robot)
    report = {"step": step_table(plant, args.repeat), "loop": loop_table(plant, args.repeat)}
    if args.push:
        protocol = PushProtocol()
        rows = []
        if args.robot == "talos":  # the balance controllers are set up for Talos's stack
            for kind, label, option in (("mpc", "balance MPC + WBC (ours)", "mpc_stiffness"), ("pd", "CoM PD + WBC (ours, baseline)", "baseline_stiffness")):
                for k in GRID if args.tune else (problem_default(option),):
                    rows.append((f"{label}, K_p {k:g}", ours_balance(kind, k, protocol)))
        rows.append(("StandingPD (joint PD, sim's reference)", ours_pd(args.robot, protocol)))
        if not args.skip_peer:
            if not args.peer_python.is_file():
                raise SystemExit(f"bench_wbc: no peer interpreter at {args.peer_python}; run scripts/peers/make_crocoddyl_venv.sh first")
            rows.append(("Crocoddyl MPC (peer, sim paused)", peer(args.peer_python, args.robot, protocol, args.peer_timeout)))
        print(f"\nbalance on {args.robot} (MuJoCo plant, 1 kHz), push protocol: {protocol}")
        print(f"{'controller':44s} {'largest push [N·s]':>19s} {'MPC step [ms]':>14s} {'WBC step [ms]':>14s} {'realtime factor':>16s}")
        for name, r in rows:
            step = f"{r['mpc_step_ms_median']:.2f}" if "mpc_step_ms_median" in r else "-"
            wbc = f"{r['wbc_step_ms_median_of_trial_means']:.2f}" if "wbc_step_ms_median_of_trial_means" in r else "-"
            print(f"{name:44s} {r['largest_impulse_Ns']:19.2f} {step:>14s} {wbc:>14s} {r['realtime_factor_median']:16.3f}")
        report["push"] = {name: r for name, r in rows}
    print("\n" + json.dumps(report))


if __name__ == "__main__":
    main()
