"""Controllers that track a :class:`~occtrl.reference.Reference` (LQT, LQR, MPC) and inverse optimal control."""

from ..reference import Reference
from .linear_constraint import LinearConstraint
from .mpc import MPC
from .system import Integrator, LinearSystem

__all__ = ["MPC", "Integrator", "LinearConstraint", "LinearSystem", "Reference"]
