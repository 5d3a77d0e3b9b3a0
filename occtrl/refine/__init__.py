"""Self-refinement (chapter section 4.2): reward-weighted optimization with one ask/tell
interface, rollouts in parallel on executors, and the dmpbbo via-point benchmark."""

from .cem import CEM
from .cmaes import CMAES
from .covariance_update import CovarianceUpdate, floor_eigenvalues
from .ilc_dmp import ILCDMP
from .mixture_search import MixtureSearch
from .optimizer import Optimizer
from .pi2 import PI2
from .pibb import PIBB
from .policies import DMPPolicy, ProMPPolicy
from .power import PoWER
from .priority_recognition import PriorityRecognition, recognize_priorities, task_rows_along
from .priority_weights import ConflictingTasksCost, PriorityProfile
from .runner import OptimizationResult, RolloutError, optimize
from .viapoint_task import ViapointTask
from .weights import cem_weights, cost_to_go, pibb_weights, power_weights, time_weights

__all__ = [
    "CEM", "CMAES", "ConflictingTasksCost", "CovarianceUpdate",
    "DMPPolicy",
    "ProMPPolicy", "ILCDMP", "MixtureSearch", "OptimizationResult", "Optimizer", "PI2", "PIBB",
    "PoWER", "PriorityProfile", "PriorityRecognition", "RolloutError", "ViapointTask", "cem_weights", "cost_to_go", "floor_eigenvalues", "optimize",
    "pibb_weights", "power_weights", "recognize_priorities", "task_rows_along", "time_weights",
]
