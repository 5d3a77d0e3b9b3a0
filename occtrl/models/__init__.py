"""Models fitted on demonstrations; each emits a :class:`~occtrl.reference.Reference`."""

from ..reference import Reference
from . import kernels
from .gpr import GPR
from .kernels import RBF, Constant, Kernel, Periodic, White

__all__ = ["Reference", "GPR", "kernels", "Kernel", "RBF", "Periodic", "White", "Constant"]
