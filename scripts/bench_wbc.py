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

- balance MPC + WBC (ours): ``occtrl.control.BalanceMPC`` (LIPM, CoP in the support
  polygon, capture constraint, 1.6 s horizon, replanned at 100 Hz from the measured CoM)
  feeding the CoM task of ``occtrl.inverse_dynamics.InverseDynamics`` (1 kHz,
  ``[CoM, torso] > [posture]``) — the whole loop sim 1 kHz + WBC 1 kHz + MPC 100 Hz in
  Python, its realtime factor measured with the controller's time included;
- CoM PD + WBC (ours, the baseline to beat): the same WBC, its CoM task at the standing CoM.

Both balance controllers' CoM gains come from the same grid (``--tune``: stiffness 30, 100,
200, 400 1/s², critically damped; the MPC's weights fixed): without ``--tune`` the problem
``balance_push_talos``'s defaults (each one's best on that grid) are run.

Run: ``PYTHONPATH=$PWD python scripts/bench_wbc.py [--tune] [--peer-python PATH] [--skip-peer]``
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
from problems._balance import ComPDBalance, MPCBalance  # noqa: E402
from problems.balance_push_talos import run as balance_problem  # noqa: E402

#: CoM-task stiffness grid of --tune (1/s^2), the same for the MPC and the baseline
GRID = (30.0, 100.0, 200.0, 400.0)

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


def problem_default(name: str) -> float:
    """A default of the problem's run() (the tuned gains)."""
    import inspect

    return float(inspect.signature(balance_problem).parameters[name].default)


def ours_balance(kind: str, stiffness: float, protocol: PushProtocol) -> dict:
    """Push search of the MPC + WBC (``kind="mpc"``) or the CoM PD + WBC (``"pd"``)."""
    plant = MujocoPlant("talos")
    rtf, mpc_steps, wbc_steps, ratio = [], [], [], 0.0

    def make():
        if kind == "pd":
            return ComPDBalance(plant, stiffness)
        return MPCBalance(plant, stiffness)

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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="talos")
    parser.add_argument("--peer-python", type=Path, default=DEFAULT_PEER)
    parser.add_argument("--skip-peer", action="store_true")
    parser.add_argument("--peer-timeout", type=float, default=5400.0, help="seconds")
    parser.add_argument("--tune", action="store_true", help=f"search both balance controllers over the CoM stiffness grid {GRID}")
    args = parser.parse_args()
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
    print("\n" + json.dumps({name: r for name, r in rows}))


if __name__ == "__main__":
    main()
