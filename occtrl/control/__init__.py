"""Controllers that track a :class:`~occtrl.reference.Reference` (LQT, LQR, MPC) and inverse optimal control.

Every controller is called the same way, ``u = controller(t, x)`` (step, measured state):
an :class:`LQTSolution`, an :class:`LQRSolution`, an :class:`LQTController` or an
:class:`MPCController`. Problem, workspace, result: :func:`lqt` returns an immutable
:class:`LQTSolution`; an :class:`MPC` is built once (QP structure, solver, preallocated
data) and :meth:`MPC.solve` returns an immutable :class:`MPCResult`.

Balance: the LIPM (:class:`LIPM`) and the LIPM plus flywheel (:class:`FlywheelLIPM`), the support polygon (:class:`SupportPolygon`) and the
balance MPC (:class:`BalanceMPC`, built once; :meth:`BalanceMPC.solve` returns an immutable
:class:`BalancePlan`).
"""

from ..reference import Reference
from .balance_mpc import BalanceMPC
from .balance_plan import BalancePlan
from .controller import Controller, LQTController, MPCController
from .flywheel_lipm import FlywheelLIPM
from .ioc import IOCResult, demo_controls, ioc_bilevel, ioc_kkt, ioc_variability, kkt_residual
from .linear_constraint import LinearConstraint
from .lipm import LIPM
from .lqr import LQRSolution, finite_horizon_lqr, lqr, lqr_continuous, solve_care, solve_dare
from .lqt import augmented_precision, lifted, lqt
from .lqt_solution import LQTSolution
from .mpc import MPC, integrator_limits
from .mpc_result import MPCResult
from .simulation import (
    ActuatorLimits,
    Delay,
    MassScale,
    MeasurementNoise,
    Plant,
    PlantEffect,
    ProcessNoise,
    Push,
    SimulationLog,
    metrics,
    simulate,
)
from .support_polygon import SupportPolygon
from .system import Integrator, LinearSystem

__all__ = [
    "ActuatorLimits",
    "BalanceMPC",
    "BalancePlan",
    "FlywheelLIPM",
    "LIPM",
    "SupportPolygon",
    "Controller",
    "Delay",
    "LQTController",
    "MPCController",
    "MassScale",
    "MeasurementNoise",
    "Plant",
    "PlantEffect",
    "ProcessNoise",
    "Push",
    "SimulationLog",
    "metrics",
    "simulate",
    "IOCResult",
    "Integrator",
    "LQRSolution",
    "LQTSolution",
    "LinearConstraint",
    "LinearSystem",
    "MPC",
    "MPCResult",
    "Reference",
    "augmented_precision",
    "demo_controls",
    "finite_horizon_lqr",
    "integrator_limits",
    "ioc_bilevel",
    "ioc_kkt",
    "ioc_variability",
    "kkt_residual",
    "lifted",
    "lqr",
    "lqr_continuous",
    "lqt",
    "solve_care",
    "solve_dare",
]
