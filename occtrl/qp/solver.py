"""Abstract base of the persistent QP solvers: set up once per structure, update values, solve."""

from __future__ import annotations

import abc
import time
from typing import Any, ClassVar

import numpy as np
import scipy.sparse as sp

from ..exceptions import InputError
from .infeasibility import certifies_infeasible
from .problem import QPProblem, primal_violation
from .result import STATUSES, QPResult, checked_status, frozen

#: Default bound on the wall time of one solve (seconds): far above any QP of this library
#: (IK, MPC, whole-body dynamics solve in well under 10 ms) and short enough that a
#: degenerate problem cannot hang a control loop.
TIME_LIMIT = 1.0


def clamp(v: np.ndarray, limit: float, out: np.ndarray | None = None) -> np.ndarray:
    """``v`` clipped to ``[-limit, limit]`` (a backend's infinity), into ``out`` when given
    (np.clip costs ten times more than this on these small vectors)."""
    out = np.maximum(v, -limit, out=out)
    return np.minimum(out, limit, out=out)


class QPSolver(abc.ABC):
    """A QP solver bound to one problem structure (:class:`QPProblem`), solved many times.

    The structure (n, the numbers of rows, and for sparse backends the sparsity patterns of
    P, A and C) is fixed at construction, where the solver sets up its workspace once;
    :meth:`update` changes values, :meth:`solve` solves. With ``warm_start=True`` a solve
    without a given start continues from the previous one (DAQP's working set, ProxQP's and
    OSQP's iterates); with ``warm_start=False`` such a solve starts cold. A start given to
    :meth:`solve` (primal and optionally dual) is used in both cases.

    Every solve is bounded in iterations (``max_iter``) and, where the solver supports it,
    in time (``time_limit``); its answer is checked: a result the solver calls optimal
    whose primal residual exceeds ``feasibility_tol`` (relative to the size of x and its rows)
    is reported ``"inaccurate"``, beyond ``sqrt(feasibility_tol)`` (or a non-finite x)
    ``"failed"`` (qrqp has claimed success 0.24 away from its rows); a solve stopped by a
    bound whose iterate carries a Farkas certificate of infeasibility is ``"infeasible"``.

    Args:
        problem: the structure and the first values.
        warm_start: continue from the previous solve when no start is given.
        max_iter: iteration bound (the backend's own default when None).
        time_limit: time bound per solve in seconds (:data:`TIME_LIMIT`; ``math.inf`` for
            none): the solver's own, or (ProxQP) checked between chunks of iterations.
        feasibility_tol: primal residual above which an "optimal" answer is not trusted,
            relative: ``feasibility_tol * (1 + max(|x|, |A x|, |C x|))``.
        options: settings passed to the solver, in its own names (they override ours).

    Raises:
        InputError: an unknown option, or values that do not fit the structure.
    """

    name: ClassVar[str] = "abstract"
    #: True for solvers working on dense matrices (the MPC then prefers its condensed form).
    dense: ClassVar[bool] = True
    #: the solver's infinity: bounds beyond it are written as it
    infinity: ClassVar[float] = 1e30
    #: True for solvers that exploit an optimal-control stage structure (``structure=``)
    structured: ClassVar[bool] = False
    #: default iteration bound
    default_max_iter: ClassVar[int] = 10000

    def __init__(
        self,
        problem: QPProblem,
        *,
        warm_start: bool = True,
        max_iter: int | None = None,
        time_limit: float = TIME_LIMIT,
        feasibility_tol: float = 1e-6,
        options: dict[str, Any] | None = None,
    ) -> None:
        if not isinstance(problem, QPProblem):
            raise InputError(f"{type(self).__name__}: expected a QPProblem, got {type(problem).__name__}")
        if max_iter is not None and (int(max_iter) != max_iter or max_iter < 1):
            raise InputError(f"{self.name}: max_iter must be a positive integer, got {max_iter}")
        if not time_limit > 0:
            raise InputError(f"{self.name}: time_limit must be > 0 seconds, got {time_limit}")
        self.n, self.n_eq, self.n_in = problem.n, problem.n_eq, problem.n_in
        self.warm_start = bool(warm_start)
        self.max_iter = int(self.default_max_iter if max_iter is None else max_iter)
        self.time_limit = float(time_limit)
        self.feasibility_tol = float(feasibility_tol)
        self.options = dict(options or {})
        self._changed: set[str] = set()
        self._setup(problem)

    # ------------------------------------------------------------------ backend interface
    @abc.abstractmethod
    def _setup(self, problem: QPProblem) -> None:
        """Allocate the buffers (``_P`` dense or ``_Px`` values, ``_q, _A, _b, _C, _l, _u,
        _lb, _ub``) and set the solver up."""

    @abc.abstractmethod
    def _solve(self, x0, y0, z0, z_box0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, str, str, int]:
        """Push the changed values (``self._changed``) and solve:
        ``(x, y, z, z_box, status, raw_status, iterations)``."""

    def reset(self) -> None:  # noqa: B027 (optional hook)
        """Forget the previous solve: the next one without a start is cold."""

    # ------------------------------------------------------------------ values
    def _set(self, field: str, value, size: int) -> None:
        buf = getattr(self, "_" + field)
        value = np.asarray(value, dtype=float)
        if value.shape != buf.shape:
            if value.ndim == 0 and buf.ndim == 1:
                value = np.full(size, float(value))
            else:
                raise InputError(f"{self.name}.update: {field} must have shape {buf.shape}, got {value.shape}")
        np.copyto(buf, value)
        self._changed.add(field)

    def update(
        self,
        *,
        P=None,
        Px: np.ndarray | None = None,
        q: np.ndarray | None = None,
        A=None,
        b: np.ndarray | None = None,
        C=None,
        l: np.ndarray | None = None,
        u: np.ndarray | None = None,
        lb: np.ndarray | None = None,
        ub: np.ndarray | None = None,
        copy: bool = True,
    ) -> None:
        """New values on the same structure (omitted ones are kept).

        Args:
            P: Hessian: dense (n, n), or sparse with the pattern given at construction.
            Px: the values of P's upper triangle in CSC order of that pattern (as OSQP).
            q, b, l, u, lb, ub: vectors as in :class:`QPProblem` (``±inf`` allowed in bounds).
            A, C: matrices of the shapes given at construction (dense, or sparse with the
                same pattern for sparse backends).
            copy: False lets a dense backend use a dense float64 ``P`` in place instead of
                copying it (the caller must not change it before :meth:`solve`; the MPC's
                condensed Hessian, rewritten by CasADi every step, saves a copy).
        """
        if P is not None and not copy and self.dense and type(P) is np.ndarray and P.dtype == np.float64 and P.shape == (self.n, self.n):
            self._P = P
            self._changed.add("P")
        elif P is not None or Px is not None:
            self._set_P(P, Px)
        if q is not None:
            self._set("q", q, self.n)
        if A is not None:
            self._set_matrix("A", A)
        if b is not None:
            self._set("b", b, self.n_eq)
        if C is not None:
            self._set_matrix("C", C)
        if l is not None:
            self._set("l", l, self.n_in)
        if u is not None:
            self._set("u", u, self.n_in)
        if lb is not None:
            self._set("lb", lb, self.n)
        if ub is not None:
            self._set("ub", ub, self.n)

    def _set_P(self, P, Px) -> None:
        """Dense backends: ``_P`` (n, n); sparse ones override."""
        if Px is not None:
            self._P[self._pr, self._pc] = Px
            self._P[self._pc, self._pr] = Px
        elif sp.issparse(P):
            self._P[...] = QPProblem(P, np.zeros(self.n)).dense_P()
        else:
            self._set("P", P, self.n)
            return
        self._changed.add("P")

    def _set_matrix(self, field: str, M) -> None:
        """Dense backends copy a dense matrix (a sparse one is densified)."""
        self._set(field, M.toarray() if sp.issparse(M) else M, 0)

    def _dense_setup(self, problem: QPProblem) -> None:
        """Dense copies of every value (the buffers of the dense backends)."""
        self._P = np.array(problem.dense_P(), dtype=float)
        if sp.issparse(problem.P):  # the map of upper-triangle values, for ``Px`` updates
            from .problem import upper_triangle

            U = upper_triangle(problem.P).tocoo()
            order = np.lexsort((U.row, U.col))
            self._pr, self._pc = U.row[order], U.col[order]
        self._q = problem.q.copy()
        self._A = problem.A.toarray() if sp.issparse(problem.A) else problem.A.copy()
        self._C = problem.C.toarray() if sp.issparse(problem.C) else problem.C.copy()
        self._b, self._l, self._u = problem.b.copy(), problem.l.copy(), problem.u.copy()
        self._lb, self._ub = problem.lb.copy(), problem.ub.copy()

    # ------------------------------------------------------------------ solve
    def solve(
        self,
        x0: np.ndarray | None = None,
        y0: np.ndarray | None = None,
        z0: np.ndarray | None = None,
        z_box0: np.ndarray | None = None,
    ) -> QPResult:
        """Solve with the current values; ``x0`` (and the multipliers ``y0, z0, z_box0``)
        start the solver when given.

        Returns:
            :class:`QPResult` (status checked against the primal residual).
        """
        t0 = time.perf_counter()
        x, y, z, zb, status, raw, it = self._solve(x0, y0, z0, z_box0)
        elapsed = time.perf_counter() - t0
        self._changed.clear()
        if status == "max_iter" and elapsed >= self.time_limit:
            status = "time_limit"
        if status in ("max_iter", "time_limit") and certifies_infeasible(x, self._A, self._b, self._C, self._l, self._u, self._lb, self._ub):
            status = "infeasible"  # stopped by a bound where a Farkas certificate says why
        r, size = self._violation_and_size(x)
        status = checked_status(status, r, size, self.feasibility_tol)
        assert status in STATUSES, status
        return QPResult(frozen(x), frozen(y), frozen(z), frozen(zb), status, int(it), elapsed, raw, r)

    def violation(self, x: np.ndarray) -> float:
        """Primal residual of ``x`` for the current values."""
        return primal_violation(x, self._A, self._b, self._C, self._l, self._u, self._lb, self._ub)

    def _violation_and_size(self, x: np.ndarray) -> tuple[float, float]:
        """Primal residual of x and ``max(|x|, |A x|, |C x|)``, the size it is relative to."""
        return primal_violation(x, self._A, self._b, self._C, self._l, self._u, self._lb, self._ub, scale=True)

    def _clip_inf(self, v: np.ndarray) -> np.ndarray:
        """``v`` with ±inf (and beyond-infinity values) written as ± the solver's infinity."""
        return clamp(v, self.infinity)

    def _check_options(self, target: Any, names: dict[str, Any]) -> None:
        for k, v in names.items():
            if not hasattr(target, k):
                raise InputError(f"solver {self.name!r}: unknown option {k!r}")
            setattr(target, k, v)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(n={self.n}, eq={self.n_eq}, rows={self.n_in}, warm_start={self.warm_start})"
