"""Models fitted on demonstrations; each emits a :class:`~occtrl.reference.Reference`."""

from ..reference import Reference
from .basis import BasisFunctions, BernsteinBasis, FourierBasis, PeriodicRadialBasis, RadialBasis
from .dmp import DMP, DMPRollout
from .least_squares import LeastSquares, parameter_covariance, polynomial_features, weighted_least_squares
from .lwr import LWR
from .periodic_dmp import PeriodicDMP, estimate_period
from .promp import ProMP

__all__ = [
    "Reference",
    "BasisFunctions",
    "BernsteinBasis",
    "FourierBasis",
    "PeriodicRadialBasis",
    "RadialBasis",
    "LeastSquares",
    "weighted_least_squares",
    "parameter_covariance",
    "polynomial_features",
    "LWR",
    "DMP",
    "DMPRollout",
    "PeriodicDMP",
    "estimate_period",
    "ProMP",
]
