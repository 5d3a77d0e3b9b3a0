"""The one QP layer of occtrl: used by the MPC, the IK and the whole-body dynamics.

One problem type, one result type, one registry of persistent solvers, one hierarchy solver.

**Problem** (:class:`QPProblem`)::

    min_x  1/2 x'Px + q'x   s.t.   A x = b,   l <= C x <= u,   lb <= x <= ub

``P`` dense (n, n) or scipy sparse (upper triangle read); infinite bounds are ``±np.inf``
everywhere (each backend translates them to its own infinity).

**Result** (:class:`QPResult`, immutable): ``x``, multipliers ``y`` (A), ``z`` (C), ``z_box``
(bounds) with ``P x + q + A'y + C'z + z_box = 0`` (positive: upper bound active),
``status`` from :data:`STATUSES` (``solved``, ``inaccurate``, ``infeasible``, ``unbounded``,
``max_iter``, ``time_limit``, ``failed``), ``iterations``, ``solve_time`` (s), ``raw_status``
(the solver's own) and ``primal_residual``. A result is ``solved`` only when the solver says so
and its primal residual passes the check.

**Solvers** (:class:`QPSolver`, by name through :func:`make_solver`; names as qpsolvers and
pink spell them)::

    "daqp"     DAQP, dual active set, dense; persistent daqp.Model, working set kept
    "osqp"     OSQP, ADMM, sparse; persistent, values updated on fixed patterns
    "proxqp"   proxsuite's dense ProxQP; persistent, warm-started
    "hpipm"    HPIPM (CasADi conic) on a stage-structured sparse QP (structure=OCPStructure)
    "qpoases", "highs", "qrqp", "conic:<plugin>"   CasADi conic plugins

A solver is set up once for a structure and solved many times::

    solver = make_solver("daqp", QPProblem(P, q, C=C, l=l, u=u, lb=lb, ub=ub))
    solver.update(q=q2, u=u2)                  # or P=..., Px= (upper-triangle values), A=..., b=...
    res = solver.solve()                       # warm: continues from the previous solve
    res = solver.solve(x0, z0=z, z_box0=zb)    # or from a given start (primal, duals)
    solver.reset()                             # next solve cold

Every solve is bounded: ``max_iter`` always, ``time_limit`` (default :data:`TIME_LIMIT` s)
the solver's own or, for ProxQP, checked between chunks of iterations; a solve stopped by a
bound reports ``infeasible`` when its iterate carries a Farkas certificate.
``solver_class(name).dense`` says whether a solver wants dense matrices;
:func:`solve_qp` is the one-shot call; :func:`solver_names` lists the names.

**Hierarchies** (:mod:`occtrl.qp.hierarchy`): strict (lexicographic) priorities over
levels of :class:`LevelRows` (equalities and inequalities minimised in least squares, then
frozen) under :class:`HardConstraints` that hold at every level (equalities, two-sided rows,
bounds): :func:`solve_hierarchy` (exact, with a :class:`HierarchyWorkspace` kept between
calls) and :func:`solve_hierarchy_daqp` (DAQP's native hierarchical QP, one call). Both
return a :class:`HierarchyResult`. :func:`solve_hierarchy` first tries one QP, the last
level's with every higher level pinned (exact when they are feasible), then a cascade of one
QP per level; each of these QPs goes first to
:class:`~occtrl.qp.equality_box_qp.EqualityBoxQP` (a warm-started primal-dual active set on
the bounds, exact, KKT-checked, its loop compiled; it declines what it cannot certify) and
else to the workspace's solver. Callers that write their levels into
:meth:`HierarchyWorkspace.level_rows` (one stacked block) save the pinned route its copies::

    ws = HierarchyWorkspace("daqp")
    levels = ws.level_rows(n, [(me0, mi0), (me1, mi1), (me2, 0)])    # write A, b, G, h in place
    res = solve_hierarchy(levels, HardConstraints(n, A=Ad, b=bd, lb=lb, ub=ub), ws, damping=1e-6)
    res.x, res.residuals, res.relaxed, res.route
"""

from .hierarchy import (
    HardConstraints,
    HierarchyResult,
    HierarchyWorkspace,
    solve_hierarchy,
    solve_hierarchy_daqp,
)
from .level_rows import LevelRows
from .problem import QPProblem
from .registry import CONIC_ROUTES, make_solver, solve_qp, solver_class, solver_names
from .result import STATUSES, QPResult
from .solver import TIME_LIMIT, QPSolver

__all__ = [
    "CONIC_ROUTES",
    "STATUSES",
    "TIME_LIMIT",
    "HardConstraints",
    "HierarchyResult",
    "HierarchyWorkspace",
    "LevelRows",
    "QPProblem",
    "QPResult",
    "QPSolver",
    "make_solver",
    "solve_hierarchy",
    "solve_hierarchy_daqp",
    "solve_qp",
    "solver_class",
    "solver_names",
]
