"""Balance on the physical plant: the balance MPC over the whole-body inverse dynamics, and
the baseline (the same inverse dynamics with a fixed-gain CoM PD). Shared by the problem
``balance_push_talos`` and ``scripts/bench_wbc.py``.

Both controllers run the same :class:`~occtrl.inverse_dynamics.InverseDynamics` at every
plant step (1 kHz) with the levels ``[CoM, torso orientation] > [posture]`` (the feet are
its contacts: wrench cones, CoP in each sole, torque and joint limits hard at every level).
They differ only in the CoM task's reference:

- ``ComPDBalance``: the standing CoM, fixed; ``c'' = K_p (c0 - c) - K_d c'``;
- ``MPCBalance``: every ``replan`` s the :class:`~occtrl.control.BalanceMPC` plans the CoP
  from the measured CoM position and velocity (LIPM, CoP in the support polygon, capture
  constraint); between replans the CoM task follows the plan's CoM position, velocity and
  acceleration (the LIPM's exact flow) with the same kind of PD on the error.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pinocchio as pin

from occtrl.control import LIPM, BalanceMPC, SupportPolygon
from occtrl.ik import ComTask, FrameTask, PostureTask
from occtrl.inverse_dynamics import AccelerationTask, InverseDynamics, SoleContact
from occtrl.sim import MujocoPlant, Trajectory

#: friction of the WBC's pyramids: half the plant's (MuJoCo's pyramidal cone of 1.0)
FRICTION = 0.5
#: the balance MPC's settings. Gentle weights (the CoP moves little for small errors): the
#: capture constraint, not the cost, puts the CoP on the polygon's edge when the state needs
#: it; no margin: the WBC already holds each sole's CoP in its rectangle by hard rows, and a
#: margin is taken off the distance the CoP can reach. Measured with the push protocol and
#: K_p = 200: weights (w_c, w_v, w_p) = (1, 1, 10) 30.0 N·s, (10, 1, 1) 30.0, (100, 10, 1)
#: 30.6: equal within the search's last bisection step; the gentle ones were kept.
MPC_SETTINGS = {"horizon": 1.6, "dt": 0.02, "com_weight": 1.0, "velocity_weight": 1.0, "cop_weight": 10.0, "margin": 0.0}


def support_polygon(plant: MujocoPlant, q: np.ndarray | None = None) -> SupportPolygon:
    """The hull of the plant's sole rectangles at ``q`` (default the standing pose), world frame."""
    q = plant.q0 if q is None else q
    robot, soles = plant.robot, plant.plant_model.soles
    X = [robot.frame_placement(q, s.frame) for s in soles]
    centers = np.array([x.act(s.center) for x, s in zip(X, soles)])
    return SupportPolygon.from_rectangles(centers, np.array([x.rotation for x in X]), np.array([s.half_size for s in soles]))


def standing_wbc(plant: MujocoPlant, com_stiffness: float) -> tuple[InverseDynamics, AccelerationTask]:
    """The inverse dynamics ``[CoM, torso] > [posture]`` on the plant's soles, and its CoM task
    (stiffness ``com_stiffness`` 1/s^2, critically damped)."""
    robot = plant.robot
    soles = [SoleContact.from_sole(s, friction=FRICTION) for s in plant.plant_model.soles]
    com = AccelerationTask(ComTask(robot, target=robot.com(plant.q0)), stiffness=com_stiffness)
    torso = AccelerationTask(FrameTask(robot, "torso_2_link", mask="orientation"), stiffness=100.0)
    posture = AccelerationTask(PostureTask(robot, plant.q0), stiffness=100.0)
    return InverseDynamics(robot, soles, [[com, torso], [posture]]), com


class _Recorder:
    """What both controllers record at every step: the WBC's report, reduced."""

    def __init__(self, wbc: InverseDynamics) -> None:
        self.wbc = wbc
        self.torque_ratio = 0.0  # max |tau| / effort over the actuated joints
        self.min_normal_force = np.inf  # N, the WBC's planned sole forces
        self.wbc_time = 0.0
        self.steps = 0
        self.relaxed_steps = 0  # steps whose top level (CoM, torso) could not hold
        self.hard_relaxed_steps = 0
        self.failed_steps = 0

    def step(self, t: float, x: np.ndarray) -> np.ndarray:
        tau = self.wbc(t, x)
        info = self.wbc.info
        lim = self.wbc.effort_limit
        on = lim > 0
        self.torque_ratio = max(self.torque_ratio, float(np.max(np.abs(info.tau[on]) / lim[on])))
        if info.local_wrenches.size:
            self.min_normal_force = min(self.min_normal_force, float(info.local_wrenches[:, 2].min()))
        self.wbc_time += info.step_time
        self.steps += 1
        self.relaxed_steps += bool(info.relaxed[0])
        self.hard_relaxed_steps += bool(info.hard_relaxed)
        self.failed_steps += info.status == "failed"
        return tau

    def report(self) -> dict[str, Any]:
        return {"torque_ratio_max": self.torque_ratio, "wbc_min_normal_force_N": self.min_normal_force,
                "wbc_step_ms_mean": 1e3 * self.wbc_time / max(self.steps, 1), "top_level_relaxed_steps": self.relaxed_steps,
                "hard_relaxed_steps": self.hard_relaxed_steps, "wbc_failed_steps": self.failed_steps}  # fmt: skip


class ComPDBalance(_Recorder):
    """Baseline: the WBC with the CoM task at the standing CoM (fixed gains). ``tau = ctrl(t, x)``."""

    def __init__(self, plant: MujocoPlant, com_stiffness: float) -> None:
        wbc, self.com = standing_wbc(plant, com_stiffness)
        super().__init__(wbc)

    __call__ = _Recorder.step


class MPCBalance(_Recorder):
    """The balance MPC every ``replan`` s, the WBC every plant step. ``tau = ctrl(t, x)``.

    Args:
        plant: the plant (its twin robot, soles, standing pose).
        com_stiffness: the CoM task's stiffness about the plan (1/s^2, critically damped).
        replan: seconds between MPC steps (0.01: 100 Hz).
        **mpc: :class:`~occtrl.control.BalanceMPC` arguments overriding :data:`MPC_SETTINGS`.

    Attributes:
        log: per MPC step ``(t, status, fallback, planned CoP (2,), measured capture point
            (2,), solve time s, iterations)``.
    """

    def __init__(self, plant: MujocoPlant, com_stiffness: float, replan: float = 0.01, **mpc: Any) -> None:
        wbc, self.com = standing_wbc(plant, com_stiffness)
        super().__init__(wbc)
        robot = plant.robot
        self.model, self.data = robot.model, robot.model.createData()
        c0 = robot.com(plant.q0)
        sole_height = np.mean([robot.frame_placement(plant.q0, s.frame).act(s.center)[2] for s in plant.plant_model.soles])
        self.z0 = float(c0[2])
        self.mpc = BalanceMPC(LIPM(self.z0 - sole_height), support_polygon(plant), target=c0[:2], **{**MPC_SETTINGS, **mpc})
        self.replan, self._next, self.plan = float(replan), 0.0, None
        self._nq = robot.nq
        self.log: list[tuple] = []

    def measure(self, x: np.ndarray) -> np.ndarray:
        """The LIPM state ``[c_x, c_y, c'_x, c'_y]`` of the robot state ``x = [q, v]``."""
        pin.centerOfMass(self.model, self.data, x[: self._nq], x[self._nq :])
        return np.r_[self.data.com[0][:2], self.data.vcom[0][:2]]

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        if self.plan is None or t >= self._next - 1e-9:
            s = self.measure(x)
            t0 = time.perf_counter()
            self.plan = plan = self.mpc.solve(t, s)
            self.log.append((t, plan.status, plan.fallback, plan.cop[0].copy(), plan.capture_point.copy(), time.perf_counter() - t0, plan.iterations))
            self._next = t + self.replan
        c, cd, cdd = self.plan.reference(t)
        self.com.set_reference(np.r_[c, self.z0], np.r_[cd, 0.0], np.r_[cdd, 0.0])
        return self.step(t, x)

    def report(self) -> dict[str, Any]:
        out = super().report()
        times = [r[5] for r in self.log]
        out.update(mpc_steps=len(self.log), mpc_step_ms_median=1e3 * float(np.median(times)) if times else float("nan"),
                   mpc_infeasible_steps=sum(r[1] == "infeasible" for r in self.log),
                   mpc_fallback_steps=sum(bool(r[2]) for r in self.log))  # fmt: skip
        return out


def centroidal_path(plant: MujocoPlant, trajectory: Trajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """CoM (T, 3), CoM velocity (T, 3) and the measured CoP (T, 2) of a recorded run (the CoP of
    the total ground wrench from the soles' wrenches, on the ground plane; NaN without
    contact force), metres."""
    robot, soles = plant.robot, plant.plant_model.soles
    data = robot.model.createData()
    T = len(trajectory.t)
    com, vcom, cop = np.empty((T, 3)), np.empty((T, 3)), np.full((T, 2), np.nan)
    for k in range(T):
        q, v = trajectory.q[k], trajectory.v[k]
        pin.centerOfMass(robot.model, data, q, v)
        com[k], vcom[k] = data.com[0], data.vcom[0]
        f = trajectory.contact_forces[k]
        origins = np.array([robot.frame_placement(q, s.frame).translation for s in soles])
        moment = (f[:, 3:] + np.cross(origins, f[:, :3])).sum(axis=0)  # about the world origin
        fz = f[:, 2].sum()
        if fz > 1.0:
            cop[k] = np.array([-moment[1], moment[0]]) / fz  # on the plane z = 0
    return com, vcom, cop
