"""The one QP form of occtrl: cost, equalities, two-sided rows, simple bounds."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..exceptions import InputError

Matrix = np.ndarray | sp.spmatrix | sp.sparray


def as_matrix(M, rows: int | None, n: int, name: str) -> np.ndarray | sp.csc_matrix:
    """``M`` as a float (rows, n) dense array or CSC matrix; None gives (0, n)."""
    if M is None:
        return np.zeros((0, n))
    if sp.issparse(M):
        M = sp.csc_matrix(M, dtype=float)
    else:
        M = np.asarray(M, dtype=float)
        if M.ndim == 1 and M.size == 0:
            M = M.reshape(0, n)
    if M.ndim != 2 or M.shape[1] != n or (rows is not None and M.shape[0] != rows):
        want = f"({'m' if rows is None else rows}, {n})"
        raise InputError(f"QP: {name} must have shape {want}, got {M.shape}")
    data = M.data if sp.issparse(M) else M
    if not np.all(np.isfinite(data)):
        raise InputError(f"QP: {name} has non-finite entries")
    return M


def as_vector(v, size: int, name: str, fill: float, allow_inf: int = 0) -> np.ndarray:
    """``v`` as a float (size,) array (``fill`` where None); ``allow_inf`` = +1 / -1 lets
    +inf / -inf through (upper / lower bounds), 0 none; NaN never."""
    if v is None:
        return np.full(size, fill)
    v = np.asarray(v, dtype=float)
    if v.ndim == 0:
        v = np.full(size, float(v))
    if v.shape != (size,):
        raise InputError(f"QP: {name} must have shape ({size},), got {v.shape}")
    bad = np.isnan(v) | (np.isinf(v) & (np.sign(v) != allow_inf))
    if bad.any():
        raise InputError(f"QP: {name} has an invalid entry at index {int(np.flatnonzero(bad)[0])} ({v[bad][0]})")
    return v


def check_order(lo: np.ndarray, hi: np.ndarray, name: str) -> None:
    """Raise when a lower bound exceeds its upper bound (names the first such row)."""
    bad = lo > hi
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputError(f"QP: {name} lower bound {lo[i]} > upper bound {hi[i]} at index {i}: infeasible by construction")


def upper_triangle(P: sp.spmatrix) -> sp.csc_matrix:
    """Upper triangle of a sparse matrix, CSC with sorted indices (the pattern backends use)."""
    U = sp.triu(sp.csc_matrix(P), format="csc")
    U.sort_indices()
    return U


@dataclass(frozen=True, eq=False)
class QPProblem:
    """``min 1/2 x'Px + q'x  s.t.  A x = b,  l <= C x <= u,  lb <= x <= ub``.

    Infinite bounds are ``±np.inf`` (every backend translates them to its own convention);
    an equality can also be written as a row of ``C`` with ``l = u``. Arrays are checked and
    kept, never modified; solvers copy the values they need.

    Args:
        P: Hessian (n, n), symmetric positive semi-definite: a dense array (full matrix) or a
            scipy sparse matrix of which only the upper triangle is read.
        q: linear cost (n,).
        A, b: equality rows (me, n) and right-hand side (me,) (None: none).
        C, l, u: two-sided rows (mi, n) and their bounds (mi,) (None: none; l None is
            -inf, u None is +inf).
        lb, ub: simple bounds (n,) (None: unbounded).

    Raises:
        InputError: wrong shapes, NaN, non-finite matrix entries, a lower bound above its
            upper bound (the row is named).
    """

    P: Matrix
    q: np.ndarray
    A: Matrix | None = None
    b: np.ndarray | None = None
    C: Matrix | None = None
    l: np.ndarray | None = None
    u: np.ndarray | None = None
    lb: np.ndarray | None = None
    ub: np.ndarray | None = None

    def __post_init__(self) -> None:
        q = np.asarray(self.q, dtype=float)
        if q.ndim != 1:
            raise InputError(f"QP: q must be a vector (n,), got shape {q.shape}")
        n = q.shape[0]
        if not np.all(np.isfinite(q)):
            raise InputError("QP: q has non-finite entries")
        P = as_matrix(self.P, n, n, "P")
        A = as_matrix(self.A, None, n, "A")
        C = as_matrix(self.C, None, n, "C")
        me, mi = A.shape[0], C.shape[0]
        b = as_vector(self.b, me, "b", 0.0)
        if self.b is None and me:
            raise InputError("QP: equality rows A need their right-hand side b")
        l = as_vector(self.l, mi, "l", -np.inf, allow_inf=-1)
        u = as_vector(self.u, mi, "u", np.inf, allow_inf=1)
        lb = as_vector(self.lb, n, "lb", -np.inf, allow_inf=-1)
        ub = as_vector(self.ub, n, "ub", np.inf, allow_inf=1)
        check_order(l, u, "row")
        check_order(lb, ub, "variable")
        for k, v in dict(P=P, q=q, A=A, b=b, C=C, l=l, u=u, lb=lb, ub=ub).items():
            object.__setattr__(self, k, v)

    @property
    def n(self) -> int:
        """Number of variables."""
        return self.q.shape[0]

    @property
    def n_eq(self) -> int:
        """Number of equality rows (A)."""
        return self.A.shape[0]

    @property
    def n_in(self) -> int:
        """Number of two-sided rows (C)."""
        return self.C.shape[0]

    @property
    def sparse(self) -> bool:
        """True when P, A or C was given sparse."""
        return sp.issparse(self.P) or sp.issparse(self.A) or sp.issparse(self.C)

    def dense_P(self) -> np.ndarray:
        """The full symmetric (n, n) Hessian (from the upper triangle when sparse)."""
        if not sp.issparse(self.P):
            return self.P
        U = upper_triangle(self.P)
        return (U + sp.triu(U, 1).T).toarray()

    def violation(self, x: np.ndarray) -> float:
        """Largest violation of an equality, row or bound at ``x`` (units of the rows; inf
        for non-finite x): the primal residual."""
        return primal_violation(x, self.A, self.b, self.C, self.l, self.u, self.lb, self.ub)

    def objective(self, x: np.ndarray) -> float:
        """``1/2 x'Px + q'x``."""
        return float(0.5 * x @ (self.dense_P() @ x) + self.q @ x)


def primal_violation(x, A, b, C, l, u, lb, ub, scale: bool = False):
    """Largest violation of ``A x = b``, ``l <= C x <= u`` and ``lb <= x <= ub`` (inf when x
    is not finite); with ``scale``, also ``max(|x|, |A x|, |C x|)`` (the size the violation is
    relative to), as a pair."""
    if not math.isfinite(float(np.add.reduce(x))):
        return (float("inf"), 1.0) if scale else float("inf")
    r, s = 0.0, 0.0
    if A.shape[0]:
        Ax = A @ x
        r = float(np.maximum.reduce(np.abs(Ax - b)))
        s = float(np.maximum.reduce(np.abs(Ax)))
    if C.shape[0]:
        Cx = C @ x
        r = max(r, float(np.maximum.reduce(Cx - u)), float(np.maximum.reduce(l - Cx)))
        if scale:
            s = max(s, float(np.maximum.reduce(np.abs(Cx))))
    r = max(r, float(np.maximum.reduce(x - ub)), float(np.maximum.reduce(lb - x)), 0.0)
    if scale:
        return r, max(s, float(np.maximum.reduce(np.abs(x))))
    return r


def dense_from_upper(pattern: sp.spmatrix, values: np.ndarray) -> np.ndarray:
    """Full symmetric (n, n) matrix from the values of an upper-triangle pattern in CSC order
    (the ``Px`` of :meth:`~occtrl.qp.QPSolver.update`)."""
    U = upper_triangle(pattern)
    U.data = np.asarray(values, dtype=float).copy()
    return (U + sp.triu(U, 1).T).toarray()
