"""Models fitted on demonstrations; each emits a :class:`~occtrl.reference.Reference`.

One protocol for what emits a Reference over time: ``model.reference(T, *, dt=None, ...)``
with ``T`` the number of steps and ``dt`` the time step in seconds stored on the Reference,
then keyword-only conditioning (``frames=`` of the task-parameterized models, ``states=``
of the state models, ``goal=``/``start=``/``tau=`` of the DMP, ``x_in=`` queries of GMR).
GPR alone takes its query inputs: ``GPR.reference(Xs, *, dt=None)``. Seeds are
``random_state`` everywhere; full covariance matrices are ``full_covariances_``;
``regress(x_in, in_dims, out_dims=None, *, priors=None, multimodal=False)`` is the same on
GMM, HMM and HSMM. The mixture and Markov models share one EM engine
(:mod:`occtrl.models.em`: its loop, stopping rule, warnings and settings checks).
"""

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
