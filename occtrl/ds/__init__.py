"""Autonomous dynamical systems ``xdot = f(x)`` learned from demonstrations (chapter
section 3.8, eq. 45, Fig. 4): GMR-DS (the unstable baseline), SEDS, CLF-DM and the
diffeomorphic DS, with the LASA benchmark metrics.

>>> import occtrl as oc
>>> demos = oc.data.lasa("Snake")
>>> ds = oc.ds.SEDS(n_components=8).fit(demos[:4])       # doctest: +SKIP
>>> run = ds.rollout(demos[4].x[:1], dt=0.01, T=2000)    # doctest: +SKIP
"""

from .clf_dm import CLFDM
from .diffeomorphic import DiffeomorphicDS
from .gmr_ds import GMRDS, LinearMixture, fit_joint_gmm
from .lyapunov import WSAQF
from .metrics import convergence_fraction, cosine_error, dtw, perturbed_starts, swept_error_area, velocity_rmse
from .policy import Policy, Rollout
from .seds import SEDS
from .training_data import TrainingData, training_data

__all__ = [
    "CLFDM",
    "DiffeomorphicDS",
    "GMRDS",
    "LinearMixture",
    "Policy",
    "Rollout",
    "SEDS",
    "TrainingData",
    "WSAQF",
    "convergence_fraction",
    "cosine_error",
    "dtw",
    "fit_joint_gmm",
    "perturbed_starts",
    "swept_error_area",
    "training_data",
    "velocity_rmse",
]
