"""Models fitted on demonstrations; each emits a :class:`~occtrl.reference.Reference`."""

from ..reference import Reference
from .gmm import GMM
from .gmr import ConditionalMixture, gmr
from .init import kbins, kmeans_plus_plus

__all__ = ["Reference", "GMM", "ConditionalMixture", "gmr", "kbins", "kmeans_plus_plus"]
