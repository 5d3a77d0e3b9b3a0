"""Controllers that track a :class:`~occtrl.reference.Reference` (LQT, LQR, MPC) and inverse optimal control."""

from ..reference import Reference
from .ioc import IOCResult, demo_controls, ioc_bilevel, ioc_kkt, ioc_variability, kkt_residual
from .lqr import LQRSolution, finite_horizon_lqr, lqr, lqr_continuous, solve_care, solve_dare
from .lqt import LQTSolution, augmented_precision, lifted, lqt
from .system import Integrator, LinearSystem

__all__ = [
    "IOCResult",
    "Integrator",
    "LQRSolution",
    "LQTSolution",
    "LinearSystem",
    "Reference",
    "augmented_precision",
    "demo_controls",
    "finite_horizon_lqr",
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
