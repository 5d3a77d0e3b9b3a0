"""The balance MPC over the whole-body inverse dynamics: the centroidal plan replanned from
the measured state, its CoM (and angular momentum) references tracked at every plant step."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pinocchio as pin

from ..control import LIPM, BalanceMPC, BalancePlan, FlywheelLIPM
from ..exceptions import InputError
from ..sim import MujocoPlant
from .balance_controller import BalanceController
from .balance_wbc import sole_polygon

#: the balance MPC's settings (:class:`~occtrl.control.BalanceMPC` arguments). Gentle CoM
#: weights (the CoP moves little for small errors): the capture constraint, not the cost,
#: puts the CoP on the polygon's edge when the state needs it; no margin: the inverse
#: dynamics already holds each sole's CoP in its rectangle by hard rows. The flywheel's
#: weights are light (the momentum is a reserve the plan may spend, the terminal rows bring
#: it back to rest).
MPC_SETTINGS = {"horizon": 1.6, "dt": 0.02, "com_weight": 1.0, "velocity_weight": 1.0, "cop_weight": 10.0, "margin": 0.0}
FLYWHEEL_SETTINGS = {"momentum_weight": 1.0, "angle_weight": 10.0, "offset_weight": 1.0}
#: Talos's upper body as a flywheel: |L| <= 40 N·m·s, |L'| <= 300 N·m, excursion <= 10 N·m·s^2
#: per horizontal axis (with a 6 kg·m^2 upper body: 1.7 rad folded at the hips). Measured in
#: balance_push_talos (CoM stiffness 100-400): (15, 100, 3) 32.5 N·s, (30, 250, 6) 33.75,
#: (40, 300, 10) 35-36.25, (60, 400, 20) 37.5; the larger, the further it folds.
FLYWHEEL_LIMITS = (40.0, 300.0, 10.0)
#: the upper body's inertia about the hips, kg·m^2 (excursion = inertia x torso angle)
TORSO_INERTIA = 6.0


def _append(v: np.ndarray, z: float) -> np.ndarray:
    """``[v, z]`` (3,) from a (2,) vector (``np.r_`` costs ~5 µs a call; this runs at 1 kHz)."""
    out = np.empty(3)
    out[:2] = v
    out[2] = z
    return out


class MPCBalance(BalanceController):
    """The balance MPC every ``replan`` s from the measured centroidal state, the inverse
    dynamics every plant step. ``tau = controller(t, x)``.

    The model is the LIPM (state ``[c, c']``) or the LIPM plus flywheel (``[c, c', lambda,
    phi]``: the measured centroidal angular momentum in CMP units and its excursion, see
    ``torso_inertia``). Between replans the CoM task follows the plan's CoM position, velocity and
    acceleration (the model's exact flow) with its PD on the error, and, with a flywheel,
    the momentum task the plan's momentum and its rate.

    Args:
        plant: the plant (its twin robot, soles, standing pose).
        com_stiffness: the CoM task's stiffness about the plan, 1/s^2 (critically damped).
        replan: seconds between MPC steps (0.01: 100 Hz).
        momentum_damping: None (torso orientation at the top level) or the momentum
            task's rate, 1/s (:func:`~occtrl.loops.balance_wbc.standing_wbc`).
        flywheel: plan with the LIPM plus flywheel (needs ``momentum_damping``).
        flywheel_limits: ``(momentum N·m·s, torque N·m, angle N·m·s^2)`` per horizontal axis.
        torso_inertia: kg·m^2: the flywheel's excursion is measured as this inertia times the
            torso's rotation from standing (``phi = I [theta_y, -theta_x] / (m g)``), the
            angle the hips can fold by; None: the integral of the measured momentum.
        **mpc: :class:`~occtrl.control.BalanceMPC` arguments overriding :data:`MPC_SETTINGS`
            (and :data:`FLYWHEEL_SETTINGS`).

    Attributes:
        mpc: the :class:`~occtrl.control.BalanceMPC`. plan: the last plan.
        log: per MPC step ``(t, status, fallback, planned CoP (2,), measured capture point
            (2,), solve time s, iterations, planned CMP (2,))``.

    Raises:
        InputError: a flywheel without a momentum task, bad settings.
    """

    def __init__(self, plant: MujocoPlant, com_stiffness: float, replan: float = 0.01, momentum_damping: float | None = None,
                 flywheel: bool = False, flywheel_limits: tuple[float, float, float] = FLYWHEEL_LIMITS, torso_inertia: float | None = TORSO_INERTIA,
                 **mpc: Any) -> None:  # fmt: skip
        if flywheel and momentum_damping is None:
            raise InputError("MPCBalance: a flywheel plan needs the momentum task (give momentum_damping)")
        if not (np.isfinite(replan) and replan > 0):
            raise InputError(f"MPCBalance replan: expected > 0 s, got {replan!r}")
        super().__init__(plant, com_stiffness, momentum_damping)
        robot = plant.robot
        self.model, self.data = robot.model, robot.model.createData()
        c0 = robot.com(plant.q0)
        sole_height = np.mean([robot.frame_placement(plant.q0, s.frame).act(s.center)[2] for s in plant.plant_model.soles])
        self.z0, height = float(c0[2]), float(c0[2] - sole_height)
        lipm = FlywheelLIPM(height, plant.mass, *flywheel_limits) if flywheel else LIPM(height)
        settings = {**MPC_SETTINGS, **(FLYWHEEL_SETTINGS if flywheel else {}), **mpc}
        self.mpc = BalanceMPC(lipm, sole_polygon(plant), target=c0[:2], **settings)
        self.flywheel = flywheel
        self.replan, self._next = float(replan), 0.0
        self.plan: BalancePlan | None = None
        self.phi, self._t_last = np.zeros(2), None
        self.torso_inertia = None if torso_inertia is None else float(torso_inertia)
        self._torso = robot.model.getFrameId("torso_2_link")
        self._R0 = robot.frame_placement(plant.q0, "torso_2_link").rotation
        self._nq = robot.nq
        self.log: list[tuple] = []

    def measure(self, x: np.ndarray) -> np.ndarray:
        """The model's state of the robot state ``x = [q, v]``: ``[c_x, c_y, c'_x, c'_y]``
        (m, m/s), with a flywheel followed by ``lambda`` (m·s) and ``phi`` (m·s^2)."""
        q, v = x[: self._nq], x[self._nq :]
        pin.centerOfMass(self.model, self.data, q, v)
        s = np.concatenate((self.data.com[0][:2], self.data.vcom[0][:2]))
        if not self.flywheel:
            return s
        if self.torso_inertia is None:
            return np.concatenate((s, self._lambda(x), self.phi))
        pin.framesForwardKinematics(self.model, self.data, q)
        th = pin.log3(self.data.oMf[self._torso].rotation @ self._R0.T)  # world rotation vector from standing, rad
        phi = self.torso_inertia * np.array([th[1], -th[0]]) / (self.mpc.model.mass * self.mpc.model.gravity)
        return np.concatenate((s, self._lambda(x), phi))

    def _lambda(self, x: np.ndarray) -> np.ndarray:
        L = pin.computeCentroidalMomentum(self.model, self.data, x[: self._nq], x[self._nq :]).angular
        return self.mpc.model.to_lambda(L)

    def set_references(self, t: float, x: np.ndarray) -> None:
        if self.flywheel:  # phi: the integral of the measured momentum (rectangle rule, plant steps)
            if self._t_last is not None:
                self.phi = self.phi + (t - self._t_last) * self._lambda(x)
            self._t_last = t
        if self.plan is None or t >= self._next - 1e-9:
            s = self.measure(x)
            t0 = time.perf_counter()
            self.plan = plan = self.mpc.solve(t, s)
            self.log.append((t, plan.status, plan.fallback, plan.cop[0].copy(), plan.capture_point.copy(), time.perf_counter() - t0,
                             plan.iterations, plan.cmp[0].copy()))  # fmt: skip
            self._next = t + self.replan
        c, cd, cdd = self.plan.reference(t)
        self.com.set_reference(_append(c, self.z0), _append(cd, 0.0), _append(cdd, 0.0))
        if self.momentum is not None:
            L, dL = self.plan.momentum_reference(t)
            self.momentum.set_reference(velocity=_append(L, 0.0), acceleration=_append(dL, 0.0))

    def report(self) -> dict[str, Any]:
        """The inverse dynamics' record and the MPC's: steps, median step time, infeasible
        (not capturable) and fallback steps."""
        out = super().report()
        times = [r[5] for r in self.log]
        out.update(mpc_steps=len(self.log), mpc_step_ms_median=1e3 * float(np.median(times)) if times else float("nan"),
                   mpc_infeasible_steps=sum(r[1] == "infeasible" for r in self.log),
                   mpc_fallback_steps=sum(bool(r[2]) for r in self.log))  # fmt: skip
        return out
