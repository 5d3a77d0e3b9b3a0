"""occtrl: learning control, from demonstrations to controllers a humanoid can trust.

The flow (chapter "Learning Control", Calinon & Lee; equation numbers are the chapter's)::

    demonstrations -> model -> Reference -> controller -> task-space commands -> prioritized IK -> q_t
     (data)          (models)   mu_t, Q_t   (control)                              (ik)          (viz)

Notation, used in every docstring:

==========  ==========================================================================
symbol      meaning
==========  ==========================================================================
M           number of demonstrations; ``m`` indexes them
T, T_m      number of time steps (of demo m); ``t`` indexes them
N           number of data points (``sum T_m`` when demos are stacked)
D           dimension of a position; ``x`` (T, D)
n, m        state and control dimensions of a linear system (``A`` (n, n), ``B`` (n, m))
K           number of Gaussian components / HMM states / basis functions
mu, Sigma   means (K, D) and covariances (K, D, D) of a model
Q_t, R      precision of the reference at step t (n, n) (zero = free), control weight (m, m)
P           number of task frames (TP-GMM); ``A_j``, ``b_j`` a frame's rotation and origin
==========  ==========================================================================

Arrays are numpy, time along axis 0. Inputs are never modified in place.
"""

from __future__ import annotations

import importlib
import importlib.util
from typing import Any

from .exceptions import InputError, OcctrlError
from .reference import Reference

__version__ = "0.1.0"

#: The subpackages and modules of the public surface (imported on first use).
_SUBPACKAGES = ("data", "models", "control", "ik", "robots", "sim", "loops", "viz", "refine", "ds", "catalog", "options")


def __getattr__(name: str) -> Any:  # lazy: `import occtrl as oc; oc.refine.CEM(...)`
    if name in _SUBPACKAGES or (not name.startswith("_") and importlib.util.find_spec(f"{__name__}.{name}") is not None):
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'occtrl' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_SUBPACKAGES})


__all__ = ["InputError", "OcctrlError", "Reference", "__version__", *_SUBPACKAGES]
