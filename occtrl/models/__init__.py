"""Models fitted on demonstrations; each emits a :class:`~occtrl.reference.Reference`."""

from ..reference import Reference
from .gmm import GMM
from .gmr import ConditionalMixture, gmr
from .hmm import HMM
from .hsmm import HSMM
from .init import kbins, kmeans_plus_plus

__all__ = ["Reference", "GMM", "ConditionalMixture", "gmr", "HMM", "HSMM", "kbins", "kmeans_plus_plus"]
