"""Models fitted on demonstrations; each emits a :class:`~occtrl.reference.Reference`."""

from ..reference import Reference
from . import kernels
from .frames import Frames, product_of_frames
from .gmm import GMM
from .gmr import ConditionalMixture, gmr
from .gpr import GPR
from .hmm import HMM
from .hsmm import HSMM
from .init import kbins, kmeans_plus_plus
from .kernels import RBF, Constant, Kernel, Periodic, White
from .tpgmm import TPGMM
from .trajectory_gaussian import TrajectoryGaussian
from .trajectory_gmm import TrajectoryGMM, dynamic_features, dynamic_operator, trajectory_from_states

__all__ = [
    "ConditionalMixture",
    "Constant",
    "dynamic_features",
    "dynamic_operator",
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
    "Periodic",
    "product_of_frames",
    "RBF",
    "Reference",
    "TPGMM",
    "trajectory_from_states",
    "TrajectoryGaussian",
    "TrajectoryGMM",
    "White",
]
