"""Models fitted on demonstrations; each emits a :class:`~occtrl.reference.Reference`."""

from ..reference import Reference
from . import kernels
from .basis import BasisFunctions, BernsteinBasis, FourierBasis, PeriodicRadialBasis, RadialBasis
from .dmp import DMP, DMPRollout
from .frames import Frames, product_of_frames
from .gmm import GMM
from .gmr import ConditionalMixture, gmr
from .gpr import GPR
from .hmm import HMM
from .hsmm import HSMM
from .init import kbins, kmeans_plus_plus
from .kernels import RBF, Constant, Kernel, Periodic, White
from .least_squares import LeastSquares, parameter_covariance, polynomial_features, weighted_least_squares
from .lwr import LWR
from .periodic_dmp import PeriodicDMP, estimate_period
from .promp import ProMP
from .tpgmm import TPGMM
from .tphsmm import TPHSMM
from .trajectory_gaussian import TrajectoryGaussian
from .trajectory_gmm import TrajectoryGMM, dynamic_features, dynamic_operator, trajectory_from_states

__all__ = [
    "BasisFunctions",
    "BernsteinBasis",
    "ConditionalMixture",
    "Constant",
    "DMP",
    "DMPRollout",
    "dynamic_features",
    "dynamic_operator",
    "estimate_period",
    "FourierBasis",
    "Frames",
    "GMM",
    "gmr",
    "GPR",
    "HMM",
    "HSMM",
    "kbins",
    "Kernel",
    "kernels",
    "kmeans_plus_plus",
    "LeastSquares",
    "LWR",
    "parameter_covariance",
    "Periodic",
    "PeriodicDMP",
    "PeriodicRadialBasis",
    "polynomial_features",
    "product_of_frames",
    "ProMP",
    "RadialBasis",
    "RBF",
    "Reference",
    "TPGMM",
    "TPHSMM",
    "trajectory_from_states",
    "TrajectoryGaussian",
    "TrajectoryGMM",
    "weighted_least_squares",
    "White",
]
