"""The QP layer: every backend against qpsolvers (peer) and the KKT conditions, persistent
updates, warm starts, bounded iterations, statuses checked against the primal residual."""

import numpy as np
import pytest
import qpsolvers
import scipy.sparse as sp

from occtrl.exceptions import InputError, UnknownNameError
from occtrl.qp import STATUSES, QPProblem, make_solver, solve_qp, solver_class, solver_names
from occtrl.qp.problem import dense_from_upper

NAMES = [n for n in solver_names() if n != "hpipm"]  # hpipm needs a stage structure (tests/test_mpc.py)
EXACT = ["daqp", "osqp", "proxqp", "qpoases", "qrqp"]


def random_problem(rng, n=10, me=3, mi=4, sparse=False):
    M = rng.standard_normal((n, n))
    P = M @ M.T + 0.1 * np.eye(n)
    q = 3 * rng.standard_normal(n)
    x0 = rng.uniform(-0.2, 0.2, n)
    A = rng.standard_normal((me, n))
    C = rng.standard_normal((mi, n))
    l, u = C @ x0 - 0.05, C @ x0 + 0.05
    l[0] = -np.inf
    lb, ub = -0.3 * np.ones(n), 0.3 * np.ones(n)
    lb[0] = -np.inf
    if sparse:
        P, A, C = sp.csc_matrix(P), sp.csc_matrix(A), sp.csc_matrix(C)
    return QPProblem(P, q, A, A @ x0, C, l, u, lb, ub)


def peer_solution(p: QPProblem, P=None):
    """qpsolvers' one-shot answer on the one-sided form G x <= h (a second code path)."""
    C = p.C.toarray() if sp.issparse(p.C) else p.C
    up, lo = np.isfinite(p.u), np.isfinite(p.l)
    G, h = np.vstack([C[up], -C[lo]]), np.r_[p.u[up], -p.l[lo]]
    A = p.A.toarray() if sp.issparse(p.A) else p.A
    return qpsolvers.solve_qp(p.dense_P() if P is None else P, p.q, G, h, A, p.b, p.lb, p.ub, solver="proxqp", eps_abs=1e-12, eps_rel=0)


def kkt_error(p: QPProblem, r) -> float:
    """Stationarity ``P x + q + A'y + C'z + z_box = 0`` and the sign of each multiplier:
    positive only at an active upper bound, negative only at an active lower one."""
    A = p.A.toarray() if sp.issparse(p.A) else p.A
    C = p.C.toarray() if sp.issparse(p.C) else p.C
    stat = np.abs(p.dense_P() @ r.x + p.q + A.T @ r.y + C.T @ r.z + r.z_box).max()
    Cx = C @ r.x
    sign = 0.0
    for z, v, lo, hi in ((r.z, Cx, p.l, p.u), (r.z_box, r.x, p.lb, p.ub)):
        sign = max(sign, np.abs(z[(z > 0) & (v < hi - 1e-5)]).max(initial=0), np.abs(z[(z < 0) & (v > lo + 1e-5)]).max(initial=0))
    return max(stat, sign)


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("sparse", [False, True])
def test_every_backend_matches_qpsolvers_and_kkt(seed, sparse):
    p = random_problem(np.random.default_rng(seed), sparse=sparse)
    ref = peer_solution(p)
    for name in NAMES:
        r = make_solver(name, p).solve()
        if name.endswith("qrqp") and r.status != "solved":  # qrqp fails here; never marked solved
            assert r.primal_residual > 1e-3 and r.status in ("failed", "max_iter")
            continue
        assert r.status == "solved", (name, r.status, r.raw_status)
        tol = 1e-5 if name in EXACT else 1e-4  # highs and CasADi's proxqp stop earlier
        np.testing.assert_allclose(r.x, ref, atol=tol, err_msg=name)
        assert kkt_error(p, r) < 10 * tol, name
        assert r.primal_residual < 1e-6 and r.solve_time > 0


@pytest.mark.parametrize("name", ["daqp", "osqp", "proxqp", "qpoases"])
def test_updates_match_a_fresh_setup_and_warm_starts_help(name):
    rng = np.random.default_rng(5)
    p = random_problem(rng)
    s = make_solver(name, p)
    first = s.solve()
    q2, u2 = 1.05 * p.q, p.u + 0.01
    s.update(q=q2, u=u2)
    warm = s.solve()
    fresh = make_solver(name, QPProblem(p.P, q2, p.A, p.b, p.C, p.l, u2, p.lb, p.ub)).solve()
    np.testing.assert_allclose(warm.x, fresh.x, atol=1e-6)
    assert warm.iterations <= fresh.iterations
    # an explicit start from the old answer (with multipliers) gives the same optimum
    s2 = make_solver(name, QPProblem(p.P, q2, p.A, p.b, p.C, p.l, u2, p.lb, p.ub), warm_start=False)
    started = s2.solve(first.x, first.y, first.z, first.z_box)
    np.testing.assert_allclose(started.x, fresh.x, atol=1e-6)


def test_sparse_values_update_equals_dense():
    """``Px`` (upper-triangle values on the pattern) and a sparse P give the dense answer."""
    rng = np.random.default_rng(6)
    p = random_problem(rng, sparse=True)
    P2 = p.dense_P() + np.diag(rng.uniform(0, 1, p.n))
    U = sp.triu(sp.csc_matrix(P2), format="csc")
    U.sort_indices()
    np.testing.assert_allclose(dense_from_upper(U, U.data), P2)
    ref = make_solver("daqp", QPProblem(P2, p.q, p.A, p.b, p.C, p.l, p.u, p.lb, p.ub)).solve().x
    for name in ("osqp", "qpoases", "daqp", "proxqp"):
        s = make_solver(name, p)
        s.update(Px=U.data)
        np.testing.assert_allclose(s.solve().x, ref, atol=1e-6, err_msg=name)
        s = make_solver(name, p)
        s.update(P=sp.csc_matrix(P2))
        np.testing.assert_allclose(s.solve().x, ref, atol=1e-6, err_msg=name)


def infeasible_mpc_qp():
    """The sparse-form MPC QP of issue 15 (velocity 3 m/s with |v| <= 0.2, |u| <= 1, dt 0.1):
    infeasible; ProxQP ran 7-13 M inner iterations (minutes) on it before its bounds."""
    import occtrl as oc
    from occtrl.control import MPC, Integrator

    system = Integrator(dim=2, order=2, dt=0.1)
    mpc = MPC(system, 10, 1e-2, u_min=-1, u_max=1, x_min=[-np.inf, -np.inf, -0.2, -0.2], x_max=[np.inf, np.inf, 0.2, 0.2],
              solver="daqp", condensed=False)  # fmt: skip
    d = mpc.qp_matrices(0, np.array([5.0, 0.0, 3.0, 0.0]), oc.Reference(np.zeros((10, 4)), np.eye(4)))
    return QPProblem(d["P"], d["q"], C=d["C"], l=d["lc"], u=d["uc"], lb=d["lw"], ub=d["uw"])


@pytest.mark.parametrize("name", ["daqp", "osqp", "proxqp", "qpoases", "highs"])
def test_infeasible_is_reported_within_the_iteration_bound(name):
    p = infeasible_mpc_qp()
    r = make_solver(name, p, max_iter=500).solve()
    assert r.status in ("infeasible", "max_iter"), (name, r.status)
    if name in ("daqp", "osqp", "proxqp"):  # (ProxQP: by the Farkas certificate of its iterate)
        assert r.status == "infeasible", (name, r.status, r.raw_status)
    if name == "proxqp":  # outer iterations bounded by max_iter, inner ones by max_iter_in (200)
        assert r.iterations <= 500 * 200
    elif r.iterations >= 0:
        assert r.iterations <= 500


def test_time_bound_reports_time_limit():
    rng = np.random.default_rng(7)
    n = 300
    M = rng.standard_normal((n, n))
    C = rng.standard_normal((400, n))
    p = QPProblem(M @ M.T + np.eye(n), 100 * rng.standard_normal(n), C=C, u=np.ones(400))
    r = make_solver("daqp", p, time_limit=1e-6).solve()
    assert r.status == "time_limit"
    assert make_solver("daqp", p).solve().status == "solved"


def test_claimed_optimum_failing_the_primal_check_is_inaccurate():
    """OSQP with a loose tolerance and no polishing says "solved"; its x misses the rows by
    more than the check allows: reported inaccurate, never solved."""
    p = random_problem(np.random.default_rng(8))
    r = make_solver("osqp", p, options={"eps_abs": 3e-3, "eps_rel": 3e-3, "polishing": False}).solve()
    assert r.raw_status == "solved" and r.primal_residual > 5e-6
    assert r.status == "inaccurate" and not r.solved and r.usable


def test_qrqp_false_success_is_caught():
    """qrqp says "success" 0.24 away from its rows (DESIGN.md: it reports success on wrong
    answers): the layer's primal check reports the solve failed."""
    r = make_solver("qrqp", random_problem(np.random.default_rng(1))).solve()
    assert r.raw_status == "success" and r.primal_residual > 0.1
    assert r.status == "failed" and not r.usable


def test_results_are_immutable_and_statuses_known():
    r = solve_qp(random_problem(np.random.default_rng(9)))
    assert r.status in STATUSES
    with pytest.raises(ValueError):
        r.x[0] = 1.0
    with pytest.raises(AttributeError):
        r.status = "failed"


def test_no_rows_at_all():
    rng = np.random.default_rng(10)
    n = 6
    M = rng.standard_normal((n, n))
    P, q = M @ M.T + np.eye(n), rng.standard_normal(n)
    ref = np.clip(np.linalg.solve(P, -q), -np.inf, np.inf)
    for name in ("daqp", "osqp", "proxqp", "qpoases"):
        np.testing.assert_allclose(solve_qp(QPProblem(P, q), name).x, ref, atol=1e-6, err_msg=name)


def test_bad_input():
    rng = np.random.default_rng(11)
    p = random_problem(rng)
    with pytest.raises(UnknownNameError, match="osqp"):
        make_solver("osq", p)
    with pytest.raises(InputError, match="unknown option"):
        make_solver("daqp", p, options={"primal_tolerance": 1e-6})
    with pytest.raises(InputError, match="index 2"):
        QPProblem(np.eye(3), np.zeros(3), lb=[0, 0, 1], ub=[1, 1, 0])
    with pytest.raises(InputError, match="shape"):
        QPProblem(np.eye(3), np.zeros(3), A=np.ones((2, 4)), b=np.zeros(2))
    with pytest.raises(InputError, match="invalid entry"):
        QPProblem(np.eye(2), np.zeros(2), lb=[np.inf, 0])
    with pytest.raises(InputError, match="non-finite"):
        QPProblem(np.eye(2), np.array([np.nan, 0.0]))
    s = make_solver("daqp", p)
    with pytest.raises(InputError, match="shape"):
        s.update(q=np.zeros(3))
    assert solver_class("daqp").dense and not solver_class("osqp").dense


def test_no_import_cycle_in_the_package():
    """The static import graph of occtrl (``from ... import`` anywhere in a module) has no
    cycle: the two backend layers had one (ik/qp_backend <-> ik/*_backend)."""
    import ast
    from pathlib import Path

    import occtrl

    root = Path(occtrl.__file__).parent
    mods = {}
    for p in root.rglob("*.py"):
        parts = ("occtrl",) + p.relative_to(root).with_suffix("").parts
        mods[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = p
    graph = {}
    for m, p in mods.items():
        pkg = m if p.name == "__init__.py" else m.rsplit(".", 1)[0]
        deps = set()
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, ast.ImportFrom):
                base = ".".join(pkg.split(".")[: len(pkg.split(".")) - node.level + 1]) if node.level else ""
                target = (base + "." + node.module if base else node.module) if node.module else base
                for a in node.names:
                    full = f"{target}.{a.name}"
                    deps.add(full if full in mods else target)
        graph[m] = {d for d in deps if d in mods and d != m}
    state: dict[str, int] = {}

    def visit(m, path):
        state[m] = 1
        for d in graph[m]:
            assert state.get(d) != 1, f"import cycle: {' -> '.join(path + [d])}"
            if d not in state:
                visit(d, path + [d])
        state[m] = 2

    for m in graph:
        if m not in state:
            visit(m, [m])


def small_infeasible_qps():
    """Infeasible by rows against bounds, by equalities against bounds, by inconsistent
    equalities, by two-sided rows against each other."""
    n, eye = 3, np.eye(3)
    return {
        "rows_vs_bounds": QPProblem(eye, np.zeros(n), C=np.array([[1.0, 1.0, 0.0]]), l=np.ones(1), ub=0.4 * np.ones(n)),
        "equality_vs_bounds": QPProblem(eye, np.ones(n), A=np.ones((1, n)), b=[2.0], lb=-np.ones(n), ub=0.5 * np.ones(n)),
        "inconsistent_equalities": QPProblem(eye, np.zeros(n), A=np.array([[1.0, 0, 0], [1.0, 0, 0]]), b=[0.0, 1.0]),
        "rows_vs_rows": QPProblem(eye, np.zeros(n), C=np.array([[1.0, 0, 0], [-1.0, 0, 0]]), l=[1.0, -0.5], u=[np.inf, np.inf],
                                  lb=-np.ones(n), ub=np.ones(n)),
    }  # fmt: skip


@pytest.mark.parametrize("case", list(small_infeasible_qps()))
@pytest.mark.parametrize("name", ["daqp", "osqp", "proxqp"])
def test_infeasible_qps_report_infeasible_within_the_bounds(name, case):
    p = small_infeasible_qps()[case]
    r = make_solver(name, p, max_iter=1000).solve()
    assert r.status == "infeasible", (name, case, r.status, r.raw_status)
    assert r.iterations <= (1000 * 200 if name == "proxqp" else 1000)  # (ProxQP: inner iterations)
    assert not r.usable


def test_proxqp_continues_across_chunks_and_stops_at_the_time_bound(monkeypatch):
    """ProxQP's solve in chunks of one outer iteration gives the one-chunk answer (DAQP's),
    and a time bound below one chunk stops it as "time_limit" after the first chunk."""
    import occtrl.qp.backends.proxqp_solver as proxqp_module

    rng = np.random.default_rng(1)
    n, m = 50, 80
    U, _ = np.linalg.qr(rng.standard_normal((n, n)))
    p = QPProblem((U * np.logspace(0, -8, n)) @ U.T, 100 * rng.standard_normal(n), C=rng.standard_normal((m, n)), l=-np.ones(m),
                  u=np.ones(m), lb=-5 * np.ones(n), ub=5 * np.ones(n))  # fmt: skip
    ref = make_solver("daqp", p).solve()
    monkeypatch.setattr(proxqp_module, "CHUNK", 1)
    r = make_solver("proxqp", p).solve()
    assert r.status == "solved" and ref.status == "solved"
    np.testing.assert_allclose(r.x, ref.x, atol=1e-6)
    stopped = make_solver("proxqp", p, time_limit=1e-9).solve()
    assert stopped.status == "time_limit" and stopped.iterations < r.iterations
