"""Controllers that track a :class:`~occtrl.reference.Reference` (LQT, LQR, MPC) and inverse optimal control."""

from ..reference import Reference
from .lqr import LQRSolution, finite_horizon_lqr, lqr, lqr_continuous, solve_care, solve_dare
from .lqt import LQTSolution, augmented_precision, lifted, lqt
from .system import Integrator, LinearSystem

__all__ = [
    "Integrator",
    "LQRSolution",
    "LQTSolution",
    "LinearSystem",
    "Reference",
    "augmented_precision",
    "finite_horizon_lqr",
    "lifted",
    "lqr",
    "lqr_continuous",
    "lqt",
    "solve_care",
    "solve_dare",
]
