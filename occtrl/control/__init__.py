"""Controllers that track a :class:`~occtrl.reference.Reference` (LQT, LQR, MPC), inverse optimal control,
and balance: the LIPM, the support polygon and the balance MPC."""

from ..reference import Reference
from .balance_mpc import BalanceMPC
from .balance_plan import BalancePlan
from .ioc import IOCResult, demo_controls, ioc_bilevel, ioc_kkt, ioc_variability, kkt_residual
from .linear_constraint import LinearConstraint
from .lipm import LIPM
from .lqr import LQRSolution, finite_horizon_lqr, lqr, lqr_continuous, solve_care, solve_dare
from .lqt import LQTSolution, augmented_precision, lifted, lqt
from .mpc import MPC, integrator_limits
from .simulation import (
    ActuatorLimits,
    Controller,
    Delay,
    LQTController,
    MassScale,
    MeasurementNoise,
    MPCController,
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
