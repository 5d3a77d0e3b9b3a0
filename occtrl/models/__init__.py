"""Models fitted on demonstrations; each emits a :class:`~occtrl.reference.Reference`."""

from ..reference import Reference
from .basis import BasisFunctions, BernsteinBasis, FourierBasis, PeriodicRadialBasis, RadialBasis
from .dmp import DMP, DMPRollout
from .frames import Frames, product_of_frames
from . import kernels
from .gmm import GMM
from .gpr import GPR
from .gmr import ConditionalMixture, gmr
from .kernels import RBF, Constant, Kernel, Periodic, White
from .hmm import HMM
from .hsmm import HSMM
from .init import kbins, kmeans_plus_plus
from .least_squares import LeastSquares, parameter_covariance, polynomial_features, weighted_least_squares
from .lwr import LWR
from .periodic_dmp import PeriodicDMP, estimate_period
from .promp import ProMP
from .tphsmm import TPHSMM
from .tpgmm import TPGMM
from .trajectory_gaussian import TrajectoryGaussian
from .trajectory_gmm import TrajectoryGMM, dynamic_features, dynamic_operator, trajectory_from_states

__all__ = [
    "Reference",
    "GMM",
    "ConditionalMixture",
    "gmr",
    "HMM",
    "HSMM",
    "kbins",
    "kmeans_plus_plus",
    "Frames",
    "product_of_frames",
    "TPGMM",
    "TPHSMM",
    "TrajectoryGaussian",
    "TrajectoryGMM",
    "dynamic_features",
    "dynamic_operator",
    "trajectory_from_states",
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
    "GPR",
    "kernels",
    "Kernel",
    "RBF",
    "Periodic",
    "White",
    "Constant",
]
