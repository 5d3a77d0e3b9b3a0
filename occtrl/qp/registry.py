"""One registry of QP solvers, named as qpsolvers (and pink) name them."""

from __future__ import annotations

from typing import Any

from ..exceptions import InputError, UnknownNameError
from .problem import QPProblem
from .result import QPResult
from .solver import QPSolver

#: solver name -> (module, class, extra constructor arguments); imported on first use
_DIRECT: dict[str, tuple[str, str, dict[str, Any]]] = {
    "daqp": ("daqp_solver", "DaqpSolver", {}),
    "osqp": ("osqp_solver", "OsqpSolver", {}),
    "proxqp": ("proxqp_solver", "ProxqpSolver", {}),
    "hpipm": ("hpipm_solver", "HpipmSolver", {}),
    "qpoases": ("conic_solver", "ConicSolver", {"plugin": "qpoases"}),
    "highs": ("conic_solver", "ConicSolver", {"plugin": "highs"}),
    "qrqp": ("conic_solver", "ConicSolver", {"plugin": "qrqp"}),
}
#: CasADi ``conic`` routes, ``"conic:<plugin>"`` (the same solvers through CasADi's interface)
CONIC_ROUTES = ("qpoases", "highs", "qrqp", "osqp", "proxqp", "daqp")


def solver_names() -> list[str]:
    """Every name :func:`make_solver` accepts."""
    return list(_DIRECT) + [f"conic:{p}" for p in CONIC_ROUTES]


def _entry(name: str) -> tuple[type[QPSolver], dict[str, Any]]:
    import importlib

    if not isinstance(name, str):
        raise InputError(f"QP solver name must be a string, got {type(name).__name__}")
    if name in _DIRECT:
        module, cls, extra = _DIRECT[name]
    elif name.startswith("conic:") and name[6:] in CONIC_ROUTES:
        module, cls, extra = "conic_solver", "ConicSolver", {"plugin": name[6:]}
    else:
        raise UnknownNameError("QP solver", name, solver_names())
    mod = importlib.import_module(f".backends.{module}", __package__)
    return getattr(mod, cls), dict(extra)


def solver_class(name: str) -> type[QPSolver]:
    """The :class:`QPSolver` subclass behind a name (e.g. to read ``.dense``).

    Raises:
        UnknownNameError: unknown name (lists the close ones).
    """
    return _entry(name)[0]


def make_solver(name: str, problem: QPProblem, **kwargs: Any) -> QPSolver:
    """A persistent solver ``name`` (see :func:`solver_names`) set up for ``problem``.

    Args:
        name: ``"daqp"``, ``"osqp"``, ``"proxqp"``, ``"hpipm"`` (needs ``structure=``),
            ``"qpoases"``, ``"highs"``, ``"qrqp"`` or ``"conic:<plugin>"``.
        problem: structure and first values.
        **kwargs: :class:`QPSolver` arguments (``warm_start``, ``max_iter``, ``time_limit``,
            ``feasibility_tol``, ``options``) and ``structure``: the stage layout of an
            optimal-control QP (:class:`~occtrl.qp.backends.hpipm_solver.OCPStructure`), used by
            the solvers that exploit it (hpipm) and ignored by the others.
    """
    cls, extra = _entry(name)
    structure = kwargs.pop("structure", None)
    if cls.structured:
        extra["structure"] = structure
    return cls(problem, **extra, **kwargs)


def solve_qp(problem: QPProblem, solver: str = "daqp", **kwargs: Any) -> QPResult:
    """Solve one QP (set up, solve, discard): the one-shot call, as ``qpsolvers.solve_problem``."""
    return make_solver(solver, problem, warm_start=False, **kwargs).solve()
