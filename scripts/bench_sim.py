"""Benchmark: the MuJoCo plant on Talos standing (1 kHz), sole boxes against foot meshes.

Per contact model (``box``: a box per sole; ``mesh``: the feet's collision meshes;
``box+self``: boxes with self-collision on, minus the pairs touching at half_sitting),
the robot standing under the same joint PD + static torques: ours is ``MujocoPlant.step``
(state mapped to Pinocchio's coordinates, torques clamped, pushes, fall check) plus
``sole_wrenches`` every step, driven by ``StandingPD``; the peer is a bare loop on the same
compiled model, the same PD written on MuJoCo's ``qpos``/``qvel`` and ``mujoco.mj_step``.
Then the whole loop ``run(plant, StandingPD)`` (realtime factor = simulated s / wall s).
Medians of interleaved repeats, BLAS on one thread. Last, the largest disagreement of
the MuJoCo <-> Pinocchio map with Pinocchio (joint frames, CoM, mass matrix, kinetic
energy, bias forces) over random states of every humanoid that loads.

Run: ``PYTHONPATH=$PWD python scripts/bench_sim.py [--steps 2000] [--repeat 5]``
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import _bench  # noqa: E402  (pins BLAS threads before numpy)
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

import occtrl as oc  # noqa: E402
from occtrl.sim import MujocoPlant, StandingPD, build_plant_model, run  # noqa: E402

CASES = {"box": {"contact": "box"}, "mesh": {"contact": "mesh"}, "box+self": {"contact": "box", "self_collision": True}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--robot", default="talos")
    args = parser.parse_args()
    rows, rates, peers = [], [], {}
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
        peers[case] = peer
    _bench.table(rows, f"MuJoCo plant, {args.robot} standing, dt 1 ms (peer: bare mj_step on the same model)")
    # the contact models against each other, round-robin so that load changes hit all alike
    times: dict[str, list[float]] = {case: [] for case in peers}
    for _ in range(args.repeat):
        for case, fn in peers.items():
            t0 = time.perf_counter()
            fn()
            times[case].append((time.perf_counter() - t0) / args.steps)
    base = statistics.median(times["box"])
    print("\nbare mj_step, contact models round-robin: steps/s (relative to box)")
    for case, ts in times.items():
        print(f"  {case:10s} {1.0 / statistics.median(ts):8.0f}  ({base / statistics.median(ts):.2f})")
    print("\nwhole loop run(plant, StandingPD) — realtime factor (simulated s / wall s), median")
    for case, r, fell in rates:
        print(f"  {case:10s} {r:6.2f}{'  (fell!)' if fell else ''}")
    print_mapping()


def mapping_errors(name: str, n: int = 20, seed: int = 0) -> dict[str, float]:
    """Largest |MuJoCo mapped - Pinocchio| over ``n`` random states (relative for the energy)."""
    pm = build_plant_model(oc.robots.load(name))
    m, robot, sm = pm.model, pm.robot, pm.state_map
    m.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    d, data = mujoco.MjData(m), robot.model.createData()
    rng = np.random.default_rng(seed)
    lo, hi = np.where(np.isfinite(robot.lower), robot.lower, -1.0), np.where(np.isfinite(robot.upper), robot.upper, 1.0)
    err = dict.fromkeys(("frames", "com", "mass matrix", "kinetic energy (rel)", "bias force"), 0.0)
    for _ in range(n):
        q, v = pin.randomConfiguration(robot.model, lo, hi), rng.normal(size=robot.nv)
        d.qpos[:] = sm.q_to_mujoco(q)
        d.qvel[:] = sm.v_to_mujoco(d.qpos, v)
        mujoco.mj_forward(m, d)
        pin.forwardKinematics(robot.model, data, q)
        for j in range(1, robot.model.njoints):
            b = m.jnt_bodyid[0 if j == 1 else m.joint(robot.model.names[j]).id]
            err["frames"] = max(err["frames"], np.abs(d.xpos[b] - data.oMi[j].translation).max(), np.abs(d.xmat[b].reshape(3, 3) - data.oMi[j].rotation).max())
        err["com"] = max(err["com"], np.abs(d.subtree_com[m.jnt_bodyid[0]] - pin.centerOfMass(robot.model, data, q)).max())
        M_mj = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M_mj)
        M = pin.crba(robot.model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        err["mass matrix"] = max(err["mass matrix"], np.abs(sm.mass_matrix_from_mujoco(d.qpos, M_mj) - M).max())
        err["kinetic energy (rel)"] = max(err["kinetic energy (rel)"], abs(d.energy[1] - 0.5 * v @ M @ v) / (0.5 * v @ M @ v))
        a0 = np.zeros(robot.nv)
        a0[:3] = sm.velocity_derivative_term(d.qpos, d.qvel)
        err["bias force"] = max(err["bias force"], np.abs(sm.force_from_mujoco(d.qpos, d.qfrc_bias) - pin.rnea(robot.model, data, q, v, a0)).max())
    return err


def print_mapping() -> None:
    print("\nMuJoCo <-> Pinocchio map, largest error over 20 random states (m, rad, kg m², N·m)")
    names = ("talos", "g1", "icub", "romeo")
    errs = {n: mapping_errors(n) for n in names}
    print(f"{'':22s}" + "".join(f"{n:>10s}" for n in names))
    for key in errs[names[0]]:
        print(f"{key:22s}" + "".join(f"{errs[n][key]:10.1e}" for n in names))


if __name__ == "__main__":
    main()
