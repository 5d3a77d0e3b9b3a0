"""Constraints that hold at every level of a hierarchy."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .problem import as_matrix, as_vector, check_order, primal_violation


@dataclass(eq=False)
class HardConstraints:
    """``A x = b``, ``l <= C x <= u``, ``lb <= x <= ub``: hard at every priority level.

    For the IK, the joint limits (bounds on dq); for the whole-body dynamics, the
    floating-base dynamics and rigid contacts (A), friction cones, centres of pressure and
    torque limits (C), and the variables' bounds. Dense arrays; ``±np.inf`` where unbounded.
    The arrays may be rewritten in place between solves (same shapes).

    Args:
        n: number of variables.
        A, b, C, l, u, lb, ub: as :class:`~occtrl.qp.QPProblem` (None: none / unbounded).
    """

    n: int
    A: np.ndarray | None = None
    b: np.ndarray | None = None
    C: np.ndarray | None = None
    l: np.ndarray | None = None
    u: np.ndarray | None = None
    lb: np.ndarray | None = None
    ub: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = int(self.n)
        self.n = n
        self.A = np.asarray(as_matrix(self.A, None, n, "hard A"))
        self.C = np.asarray(as_matrix(self.C, None, n, "hard C"))
        self.b = as_vector(self.b, self.A.shape[0], "hard b", 0.0)
        self.l = as_vector(self.l, self.C.shape[0], "hard l", -np.inf, allow_inf=-1)
        self.u = as_vector(self.u, self.C.shape[0], "hard u", np.inf, allow_inf=1)
        self.lb = as_vector(self.lb, n, "hard lb", -np.inf, allow_inf=-1)
        self.ub = as_vector(self.ub, n, "hard ub", np.inf, allow_inf=1)
        check_order(self.l, self.u, "hard row")
        check_order(self.lb, self.ub, "hard bound")

    @classmethod
    def bounds(cls, lb: np.ndarray, ub: np.ndarray) -> HardConstraints:
        """Simple bounds only (the IK's joint limits)."""
        return cls(len(lb), lb=lb, ub=ub)

    @property
    def n_eq(self) -> int:
        return self.A.shape[0]

    @property
    def n_in(self) -> int:
        return self.C.shape[0]

    def violation(self, x: np.ndarray) -> float:
        """Largest violation at ``x``."""
        return primal_violation(x, self.A, self.b, self.C, self.l, self.u, self.lb, self.ub)
