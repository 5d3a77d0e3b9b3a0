"""Peer: Crocoddyl whole-body MPC keeping Talos standing on the occtrl MuJoCo plant.

Runs in the peer's own virtual environment (``scripts/peers/make_crocoddyl_venv.sh``:
pin 4.0.0 + crocoddyl 3.2.1 + mujoco; never in the project's environment, where pin 4.1.0
and crocoddyl 3.2.1 corrupt memory). This checkout's ``occtrl`` is put on ``sys.path``, so
the loop closes on the very ``occtrl.sim.MujocoPlant`` our controllers use, and the pushes
are ``occtrl.sim.PushProtocol``'s.

Problem (the standing-balance problem of Dantec et al., ICRA 2021, as in Crocoddyl's own
Talos examples): contact forward dynamics with two 6D sole contacts (Baumgarte gains
[0, 50]), running costs: state regularization to the standing pose (posture), control
regularization, CoM position at its standing value, and a linearized wrench cone per sole
(friction 0.7, the plant's sole rectangles, quadratic barrier); terminal: state and CoM.
N = 100 knots of 10 ms (1 s horizon), FDDP, warm-started by shifting the last solution,
ONE iteration per MPC step (every 10 ms of plant time). Between MPC steps the plant runs
at 1 kHz on ``u = u₀ - K₀ (x ⊖ x_ref)`` (Crocoddyl's Riccati gains, x_ref interpolated
between the first two knots). The simulation is paused while the MPC computes: a step
takes far longer than 10 ms here, so the loop cannot run in real time; the realtime factor
is reported for the record.

Output: one JSON object on stdout (progress on stderr): the MPC step time (median, in ms,
one ``solve(maxiter=1)`` including its calc/calcDiff), the largest recovered push (N·s)
under the protocol, the trials, versions.

Run: ``$VENV/bin/python scripts/peers/crocoddyl_balance.py [--step 10 --resolution 1]``
(``scripts/bench_wbc.py`` does it as a subprocess).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # this checkout's occtrl

import crocoddyl  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

from occtrl.sim import MujocoPlant, PushProtocol  # noqa: E402

DT, N = 0.01, 100
MU = 0.7
#: cost weights (Crocoddyl's Talos examples' structure); BASE_ROT weighs the base orientation
#: in the posture residual (joints 0.01, velocities 10)
WEIGHTS = {"state": 1e-1, "control": 1e-3, "com": 1e3, "cone": 1e1, "base_rot": 10.0}


def build_problem(plant: MujocoPlant, x0: np.ndarray) -> crocoddyl.ShootingProblem:
    robot = plant.robot
    model = robot.model
    state = crocoddyl.StateMultibody(model)
    actuation = crocoddyl.ActuationModelFloatingBase(state)
    nu = actuation.nu
    data = model.createData()
    q0 = x0[: model.nq]
    pin.framesForwardKinematics(model, data, q0)
    com0 = pin.centerOfMass(model, data, q0)

    def differential(terminal: bool) -> crocoddyl.DifferentialActionModelContactFwdDynamics:
        contacts = crocoddyl.ContactModelMultiple(state, nu)
        costs = crocoddyl.CostModelSum(state, nu)
        for sole in plant.plant_model.soles:
            fid = model.getFrameId(sole.frame)
            contact = crocoddyl.ContactModel6D(state, fid, data.oMf[fid], pin.LOCAL_WORLD_ALIGNED, nu, np.array([0.0, 50.0]))
            contacts.addContact(f"{sole.name}_contact", contact)
            if not terminal:
                # the cone is centred on the frame: shrink the rectangle by its offset from it
                box = 2.0 * (sole.half_size - np.abs(sole.center[:2]))
                cone = crocoddyl.WrenchCone(np.eye(3), MU, box, 4, True)
                act = crocoddyl.ActivationModelQuadraticBarrier(crocoddyl.ActivationBounds(cone.lb, cone.ub))
                residual = crocoddyl.ResidualModelContactWrenchCone(state, fid, cone, nu, True)
                costs.addCost(f"{sole.name}_cone", crocoddyl.CostModelResidual(state, act, residual), WEIGHTS["cone"])
        weights = np.concatenate([np.zeros(3), WEIGHTS["base_rot"] * np.ones(3), 0.01 * np.ones(model.nv - 6), 10.0 * np.ones(model.nv)])
        posture = crocoddyl.CostModelResidual(
            state, crocoddyl.ActivationModelWeightedQuad(weights**2), crocoddyl.ResidualModelState(state, x0, nu)
        )
        costs.addCost("posture", posture, WEIGHTS["state"] * (10.0 if terminal else 1.0))
        costs.addCost("com", crocoddyl.CostModelResidual(state, crocoddyl.ResidualModelCoMPosition(state, com0, nu)), WEIGHTS["com"])
        if not terminal:
            costs.addCost("control", crocoddyl.CostModelResidual(state, crocoddyl.ResidualModelControl(state, nu)), WEIGHTS["control"])
        return crocoddyl.DifferentialActionModelContactFwdDynamics(state, actuation, contacts, costs, 0.0, True)

    running = crocoddyl.IntegratedActionModelEuler(differential(False), DT)
    terminal = crocoddyl.IntegratedActionModelEuler(differential(True), 0.0)
    return crocoddyl.ShootingProblem(x0, [running] * N, terminal)


class CrocoddylMPC:
    """``tau = mpc(t, x)``: one FDDP iteration every ``DT`` of plant time, Riccati feedback between."""

    def __init__(self, plant: MujocoPlant, warm: tuple[list, list]) -> None:
        self.plant = plant
        self.problem = build_problem(plant, np.concatenate([plant.q0, np.zeros(plant.robot.nv)]))
        self.solver = crocoddyl.SolverFDDP(self.problem)
        self.xs, self.us = [x.copy() for x in warm[0]], [u.copy() for u in warm[1]]
        self.state = self.problem.runningModels[0].state
        self.every = int(round(DT / plant.dt))
        self.step_times: list[float] = []
        self._k = -1

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        k = int(round(t / self.plant.dt))
        if k % self.every == 0 and k != self._k:
            self._k = k
            self.problem.x0 = x
            xs = [x, *self.xs[2:], self.xs[-1]]  # shift the last solution by one knot
            us = [*self.us[1:], self.us[-1]]
            start = time.perf_counter()
            self.solver.solve(xs, us, 1, False)
            self.step_times.append(time.perf_counter() - start)
            self.xs, self.us = list(self.solver.xs), list(self.solver.us)
            self.K0, self.u0 = np.array(self.solver.K[0]), np.array(self.solver.us[0])
            self.x0, self.dx01 = np.array(self.solver.xs[0]), self.state.diff(self.solver.xs[0], self.solver.xs[1])
        s = ((k % self.every) / self.every) if self.every > 1 else 0.0
        x_ref = self.state.integrate(self.x0, s * self.dx01)
        return self.u0 - self.K0 @ self.state.diff(x_ref, x)


def warm_start(plant: MujocoPlant, iterations: int) -> tuple[list, list]:
    x0 = np.concatenate([plant.q0, np.zeros(plant.robot.nv)])
    problem = build_problem(plant, x0)
    xs = [x0] * (N + 1)
    us = problem.quasiStatic([x0] * N)
    solver = crocoddyl.SolverFDDP(problem)
    solver.solve(xs, us, iterations, False)
    return list(solver.xs), list(solver.us)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="talos")
    parser.add_argument("--step", type=float, default=None, help="impulse increment, N·s (default: the protocol's)")
    parser.add_argument("--resolution", type=float, default=None, help="bisection width, N·s (default: the protocol's)")
    parser.add_argument("--max-impulse", type=float, default=None)
    parser.add_argument("--warm-iterations", type=int, default=20)
    parser.add_argument("--standing-only", action="store_true", help="one unpushed trial: the step time only")
    parser.add_argument("--impulses", type=float, nargs="*", help="run these trials only (N·s), no search")
    parser.add_argument("--weight", action="append", default=[], metavar="NAME=VALUE", help=f"cost weight override, of {sorted(WEIGHTS)}")
    args = parser.parse_args()
    for item in args.weight:
        name, _, value = item.partition("=")
        if name not in WEIGHTS:
            raise SystemExit(f"crocoddyl_balance: unknown weight {name!r} (of {sorted(WEIGHTS)})")
        WEIGHTS[name] = float(value)
    base = PushProtocol()
    overrides = {k: v for k, v in (("step", args.step), ("resolution", args.resolution), ("max_impulse", args.max_impulse)) if v is not None}
    protocol = PushProtocol(**{**base.__dict__, **overrides})
    plant = MujocoPlant(args.robot)
    warm = warm_start(plant, args.warm_iterations)
    times: list[float] = []
    rtf: list[float] = []

    def recovers(impulse: float) -> bool:
        mpc = CrocoddylMPC(plant, warm)
        tr = protocol.trial(plant, mpc, impulse)
        times.extend(mpc.step_times)
        rtf.append(tr.realtime_factor)
        outcome = f"fell at {tr.fall_time:.2f} s ({tr.fall_reason})" if tr.fell else "stood"
        sys.stderr.write(f"[crocoddyl] {impulse:6.2f} N·s: {outcome}; MPC step median {1e3 * statistics.median(mpc.step_times):.0f} ms\n")
        sys.stderr.flush()
        return not tr.fell

    if args.standing_only or args.impulses:
        trials = [(J, recovers(J)) for J in (args.impulses or [0.0])]
        best = float("nan")
    else:
        best, trials = protocol.largest_recovered(recovers)
    out = {
        "peer": "crocoddyl",
        "versions": {"crocoddyl": crocoddyl.__version__, "pinocchio": pin.__version__, "mujoco": mujoco.__version__},
        "robot": args.robot,
        "problem": {"N": N, "dt_s": DT, "solver": "FDDP", "iterations_per_step": 1, "mu": MU, "contacts": "2 x ContactModel6D", "weights": WEIGHTS},
        "mpc_step_ms_median": 1e3 * statistics.median(times),
        "mpc_step_ms_p90": 1e3 * float(np.percentile(times, 90)),
        "mpc_steps": len(times),
        "largest_impulse_Ns": None if np.isnan(best) else best,
        "trials": trials,
        "protocol": {k: (list(v) if isinstance(v, tuple) else v) for k, v in protocol.__dict__.items()},
        "simulation_paused_while_solving": True,
        "realtime_factor_median": statistics.median(rtf),
    }
    json.dump(out, sys.stdout)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
