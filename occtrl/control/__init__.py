"""Controllers that track a :class:`~occtrl.reference.Reference` (LQT, LQR, MPC) and inverse optimal control."""

from ..reference import Reference
from .ioc import IOCResult, demo_controls, ioc_bilevel, ioc_kkt, ioc_variability, kkt_residual
from .linear_constraint import LinearConstraint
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
from .system import Integrator, LinearSystem

__all__ = [
    "ActuatorLimits",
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
