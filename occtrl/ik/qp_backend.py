"""Abstract base of the QP backends: one persistent solver per QP structure."""

from __future__ import annotations

import abc

import numpy as np

#: what the backends receive in place of an infinite bound
BIG = 1e20


class QPBackend(abc.ABC):
    """Solve ``min 1/2 x'Hx + g'x  s.t.  A x = b,  C x <= u,  lb <= x <= ub``.

    A backend keeps its solver workspace between calls and warm-starts from the previous
    solution; it rebuilds only when the dimensions (n, rows of A, rows of C) change.
    ``lb``/``ub`` may hold ``-inf``/``inf``.

    Attributes:
        name: backend name (``"proxsuite"``, ``"osqp"``, ``"daqp"``).
        iterations: iterations of the last solve.
        ok: False when the last solve did not report optimality.
    """

    name = "abstract"

    def __init__(self, eps: float = 1e-9) -> None:
        self.eps = eps
        self.iterations = 0
        self.ok = True
        self._shape: tuple[int, int, int] | None = None

    def solve(self, H: np.ndarray, g: np.ndarray, A: np.ndarray, b: np.ndarray, C: np.ndarray, u: np.ndarray,
              lb: np.ndarray, ub: np.ndarray) -> np.ndarray:
        """Optimal x (n,). Shapes: H (n, n), g (n,), A (me, n), b (me,), C (mi, n), u (mi,), lb/ub (n,)."""
        shape = (H.shape[0], A.shape[0], C.shape[0])
        lb = np.maximum(lb, -BIG)
        ub = np.minimum(ub, BIG)
        u = np.minimum(u, BIG)
        if shape != self._shape:
            self._setup(H, g, A, b, C, u, lb, ub)
            self._shape = shape
        else:
            self._update(H, g, A, b, C, u, lb, ub)
        return self._solve()

    @abc.abstractmethod
    def _setup(self, H, g, A, b, C, u, lb, ub) -> None: ...

    @abc.abstractmethod
    def _update(self, H, g, A, b, C, u, lb, ub) -> None: ...

    @abc.abstractmethod
    def _solve(self) -> np.ndarray: ...


def make_backend(name: str) -> QPBackend:
    """A backend by name: ``"proxsuite"``, ``"osqp"`` or ``"daqp"``."""
    from ..exceptions import UnknownNameError

    if name == "proxsuite":
        from .proxsuite_backend import ProxsuiteBackend

        return ProxsuiteBackend()
    if name == "osqp":
        from .osqp_backend import OsqpBackend

        return OsqpBackend()
    if name == "daqp":
        from .daqp_backend import DaqpBackend

        return DaqpBackend()
    raise UnknownNameError("QP backend", name, ["proxsuite", "osqp", "daqp"])
