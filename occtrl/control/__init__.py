"""Controllers that track a :class:`~occtrl.reference.Reference` (LQT, LQR, MPC) and inverse optimal control."""

from ..reference import Reference
from .lqt import LQTSolution, augmented_precision, lifted, lqt
from .system import Integrator, LinearSystem

__all__ = ["Integrator", "LQTSolution", "LinearSystem", "Reference", "augmented_precision", "lifted", "lqt"]
