"""Benchmark: balance on the physical plant (Talos on MuJoCo, 1 kHz) under the push protocol.

Every controller is measured on the same ``occtrl.sim.MujocoPlant`` with the same
``occtrl.sim.PushProtocol`` (torso push, +x, 0.1 s, after 0.5 s standing, 2.5 s to recover;
impulses 10, 20, ... N·s until a fall, then bisection to 1 N·s):

- ``StandingPD``: joint PD about half_sitting + static torques (the plant's reference
  controller; no balance strategy) — ours, in this environment;
- Crocoddyl whole-body MPC (two 6D contacts, wrench cones, CoM and posture costs, N = 100 x
  10 ms, FDDP warm-started, 1 iteration per step) — the peer, in its own virtual
  environment (``scripts/peers/make_crocoddyl_venv.sh``), run as a subprocess of this
  script (``scripts/peers/crocoddyl_balance.py``) on this checkout's plant. Its MPC step is
  far slower than 10 ms here, so its simulation is paused while it computes.

Our whole-body controller (inverse dynamics QP + balance MPC) joins this table when it lands.

``--loops``: realtime factors of the tracking loops of :mod:`occtrl.loops` on the problems'
own settings (simulated seconds per wall-clock second, controller included; median of
repeats), against the bare plant loop (``StandingPD`` on the same MuJoCo plant: the
ceiling of a Python loop at 1 kHz) in the same run:

- physical, learned impedance: ``hsmm_wbc_talos``'s drawing (LQT gains -> inverse
  dynamics [CoM, torso] > [hand] > [posture] at 1 kHz -> MuJoCo), unpushed;
- physical, MPC: ``mpc_bimanual_talos`` on MuJoCo (MPC at 50 Hz -> inverse dynamics at 1 kHz);
- kinematic: ``hsmm_lqt_talos``'s strict-IK tracking (one IK step per LQT step).

Run: ``PYTHONPATH=$PWD python scripts/bench_wbc.py [--peer-python PATH] [--skip-peer] [--loops | --loops-only]``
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

import _bench  # noqa: E402,F401  (pins BLAS threads before numpy)

import occtrl as oc  # noqa: E402
from occtrl.sim import MujocoPlant, PushProtocol, StandingPD, run  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_PEER = Path(os.environ.get("OCCTRL_PEERS", Path.home() / ".cache" / "occtrl" / "peers")) / "crocoddyl" / "bin" / "python"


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


def loops_rtf(repeats: int, duration: float) -> list[tuple[str, dict]]:
    """Realtime factors of the loops (see the module docstring), median of ``repeats``."""
    import tempfile

    import numpy as np

    rows = []
    plant = MujocoPlant("talos")
    pd = StandingPD(plant.robot)
    bare = []
    for _ in range(repeats):
        plant.reset()
        bare.append(run(plant, pd, duration).realtime_factor)
    rows.append(("bare plant loop (StandingPD, peer)", {"rtf": bare, "step_ms": float("nan")}))

    w = _problem("hsmm_wbc_talos")
    m = w._model(7, 200, 5, 0, 1e-4, "position", 1.0)
    c = w._controller(plant, m, 100.0, 1.5, 0.3)
    rtf, step = [], []
    for _ in range(repeats):
        plant.reset()
        r, _ = c.loop.run(c.policy, c.t_plan + duration)
        rtf.append(r.realtime_factor)
        step.append(1e3 * float(np.nanmedian(r.step_times)))
    rows.append(("physical: learned impedance (hsmm_wbc_talos)", {"rtf": rtf, "step_ms": statistics.median(step)}))

    b = _problem("mpc_bimanual_talos")
    rtf = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeats):
            rtf.append(b.run(Path(tmp), html=False, compare_unpushed=False)["realtime_factor"])
    rows.append(("physical: MPC 50 Hz + WBC (mpc_bimanual_talos)", {"rtf": rtf, "step_ms": float("nan")}))

    k = _problem("hsmm_lqt_talos")
    p = k._plan(7, 200, 5, 0, 1e-3, {})
    rtf, step = [], []
    for _ in range(repeats):
        times: dict = {}
        tracked = k._track(p.sol.x[:, :2], p.extent, 50, p.dt, times)
        rtf.append(len(tracked.targets) * p.dt / times["ik_s"])
        step.append(1e3 * float(np.median(tracked.step_times)))
    rows.append(("kinematic: strict IK (hsmm_lqt_talos)", {"rtf": rtf, "step_ms": statistics.median(step)}))
    return rows


def print_loops(rows: list[tuple[str, dict]]) -> None:
    peer = statistics.median(rows[0][1]["rtf"])
    print(f"\nrealtime factor of the loops (BLAS 1 thread, median of {len(rows[0][1]['rtf'])}; load {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs)")
    print(f"{'loop':48s} {'RTF':>7s} {'min':>7s} {'max':>7s} {'WBC/IK step [ms]':>17s} {'RTF / bare loop':>16s}")
    for name, r in rows:
        med = statistics.median(r["rtf"])
        print(f"{name:48s} {med:7.3f} {min(r['rtf']):7.3f} {max(r['rtf']):7.3f} {r['step_ms']:17.3f} {med / peer:16.3f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="talos")
    parser.add_argument("--peer-python", type=Path, default=DEFAULT_PEER)
    parser.add_argument("--skip-peer", action="store_true")
    parser.add_argument("--peer-timeout", type=float, default=5400.0, help="seconds")
    parser.add_argument("--loops", action="store_true", help="also measure the realtime factors of the tracking loops")
    parser.add_argument("--loops-only", action="store_true", help="only the tracking loops")
    parser.add_argument("--repeats", type=int, default=3, help="repeats of each loop measurement")
    parser.add_argument("--duration", type=float, default=2.0, help="simulated seconds per loop measurement")
    args = parser.parse_args()
    if args.loops or args.loops_only:
        loops = loops_rtf(args.repeats, args.duration)
        print_loops(loops)
        if args.loops_only:
            print("\n" + json.dumps({name: r for name, r in loops}))
            return
    protocol = PushProtocol()
    rows = [("StandingPD (ours, baseline)", ours_pd(args.robot, protocol))]
    if not args.skip_peer:
        if not args.peer_python.is_file():
            raise SystemExit(f"bench_wbc: no peer interpreter at {args.peer_python}; run scripts/peers/make_crocoddyl_venv.sh first")
        rows.append(("Crocoddyl MPC (peer, sim paused)", peer(args.peer_python, args.robot, protocol, args.peer_timeout)))
    print(f"\nbalance on {args.robot} (MuJoCo plant, 1 kHz), push protocol: {protocol}")
    print(f"{'controller':36s} {'largest push [N·s]':>19s} {'MPC step [ms]':>14s} {'realtime factor':>16s}")
    for name, r in rows:
        step = f"{r['mpc_step_ms_median']:.1f}" if "mpc_step_ms_median" in r else "-"
        print(f"{name:36s} {r['largest_impulse_Ns']:19.2f} {step:>14s} {r['realtime_factor_median']:16.3f}")
    print("\n" + json.dumps({name: r for name, r in rows}))


if __name__ == "__main__":
    main()
