"""Benchmark: the MuJoCo plant on Talos standing (1 kHz), sole boxes against foot meshes.

Per contact model (``box``: a box per sole; ``mesh``: the feet's collision meshes;
``box+self``: boxes with self-collision on, minus the pairs touching at half_sitting),
the robot standing under the same joint PD + static torques: ours is ``MujocoPlant.step``
(state mapped to Pinocchio's coordinates, torques clamped, pushes, fall check) plus
``sole_wrenches`` every step, driven by ``StandingPD``; the peer is a bare loop on the same
compiled model, the same PD written on MuJoCo's ``qpos``/``qvel`` and ``mujoco.mj_step``.
Then the whole loop ``run(plant, StandingPD)`` (realtime factor = simulated s / wall s).
Medians of interleaved repeats, BLAS on one thread.

Run: ``PYTHONPATH=$PWD python scripts/bench_sim.py [--steps 2000] [--repeat 5]``
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import argparse  # noqa: E402
import statistics  # noqa: E402

import _bench  # noqa: E402  (pins BLAS threads before numpy)
import mujoco  # noqa: E402

from occtrl.sim import MujocoPlant, StandingPD, run  # noqa: E402

CASES = {"box": {"contact": "box"}, "mesh": {"contact": "mesh"}, "box+self": {"contact": "box", "self_collision": True}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--robot", default="talos")
    args = parser.parse_args()
    rows, rates = [], []
    for case, kw in CASES.items():
        plant = MujocoPlant(args.robot, **kw)
        ctrl = StandingPD(plant.robot)
        m, d = plant.model, mujoco.MjData(plant.model)
        act, qi, vi = plant._actuated, plant.map.qpos_index[plant._actuated], plant.map.dof_index[plant._actuated]
        ff, kp, kd, ref = ctrl.tau_static[act], ctrl.kp[act], ctrl.kd[act], ctrl.q_ref[7:][act]

        def ours() -> None:
            plant.reset()
            for _ in range(args.steps):
                plant.step(ctrl(plant.t, plant.x))
                plant.sole_wrenches()

        def peer() -> None:
            mujoco.mj_resetData(m, d)
            d.qpos[:] = plant.map.q_to_mujoco(plant.q0)
            for _ in range(args.steps):
                d.ctrl[:] = ff + kp * (ref - d.qpos[qi]) - kd * d.qvel[vi]
                mujoco.mj_step(m, d)

        t_ours, t_peer = _bench.interleaved(ours, peer, repeat=args.repeat)
        rows.append((f"{args.robot} {case}: step + wrenches", t_ours / args.steps, t_peer / args.steps,
                     f"{args.steps / t_ours:6.0f} vs {args.steps / t_peer:6.0f} steps/s; ncon {d.ncon}"))  # fmt: skip
        rtf = []
        for _ in range(args.repeat):
            plant.reset()
            tr = run(plant, ctrl, args.steps * plant.dt)
            rtf.append(tr.realtime_factor)
        rates.append((case, statistics.median(rtf), tr.fell))
    _bench.table(rows, f"MuJoCo plant, {args.robot} standing, dt 1 ms (peer: bare mj_step on the same model)")
    print("\nwhole loop run(plant, StandingPD) — realtime factor (simulated s / wall s), median")
    for case, r, fell in rates:
        print(f"  {case:10s} {r:6.2f}{'  (fell!)' if fell else ''}")


if __name__ == "__main__":
    main()
