"""The IK's solvers as plain functions: strict (lexicographic), weighted, nullspace projection."""

from .nullspace import damped_pinv_svd, generalized_projector, solve_nullspace
from .strict import HIERARCHIES, solve_strict
from .weighted import solve_weighted

__all__ = ["HIERARCHIES", "damped_pinv_svd", "generalized_projector", "solve_nullspace", "solve_strict", "solve_weighted"]
