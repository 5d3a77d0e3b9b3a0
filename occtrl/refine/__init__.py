"""Self-refinement (chapter section 4.2): reward-weighted optimization with one ask/tell
interface, rollouts in parallel on executors, and the dmpbbo via-point benchmark."""

from .cem import CEM
from .cmaes import CMAES
from .covariance_update import CovarianceUpdate, floor_eigenvalues
from .mixture_search import MixtureSearch
from .optimizer import Optimizer
from .pi2 import PI2
from .pibb import PIBB
from .power import PoWER
from .runner import OptimizationResult, RolloutError, optimize
from .viapoint_task import ViapointTask
from .weights import cem_weights, cost_to_go, pibb_weights, power_weights, time_weights

__all__ = [
    "CEM", "CMAES", "CovarianceUpdate", "MixtureSearch", "OptimizationResult", "Optimizer", "PI2", "PIBB",
    "PoWER", "RolloutError", "ViapointTask", "cem_weights", "cost_to_go", "floor_eigenvalues", "optimize",
    "pibb_weights", "power_weights", "time_weights",
]
