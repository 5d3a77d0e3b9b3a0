"""Controllers that track a :class:`~occtrl.reference.Reference` (LQT, LQR, MPC) and inverse optimal control."""

from ..reference import Reference
from .system import Integrator, LinearSystem

__all__ = ["Integrator", "LinearSystem", "Reference"]
