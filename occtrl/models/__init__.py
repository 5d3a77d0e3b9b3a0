"""Models fitted on demonstrations; each emits a :class:`~occtrl.reference.Reference`."""

from ..reference import Reference
from .frames import Frames, product_of_frames
from .gmm import GMM
from .gmr import ConditionalMixture, gmr
from .hmm import HMM
from .hsmm import HSMM
from .init import kbins, kmeans_plus_plus
from .tpgmm import TPGMM
from .trajectory_gaussian import TrajectoryGaussian
from .trajectory_gmm import TrajectoryGMM, dynamic_features, dynamic_operator, trajectory_from_states

__all__ = [
    "ConditionalMixture",
    "Frames",
    "GMM",
    "HMM",
    "HSMM",
    "Reference",
    "TPGMM",
    "TrajectoryGMM",
    "TrajectoryGaussian",
    "dynamic_features",
    "dynamic_operator",
    "gmr",
    "kbins",
    "kmeans_plus_plus",
    "product_of_frames",
    "trajectory_from_states",
]
