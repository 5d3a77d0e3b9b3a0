"""EqualityBoxQP (the pinned route's exact QP) against qpsolvers' ProxQP, and its C loop against its numpy loop."""

import ctypes
import shutil

import numpy as np
import pytest
import qpsolvers

from occtrl.exceptions import InputError
from occtrl.qp import _equality_box_kernel as _k
from occtrl.qp.equality_box_qp import EqualityBoxQP


def problem(rng, n=12, m=5, box=0.3):
    M = rng.standard_normal((n, n))
    H = M @ M.T + 0.1 * np.eye(n)
    g = 2 * rng.standard_normal(n)
    E = rng.standard_normal((m, n))
    x0 = rng.uniform(-0.5 * box, 0.5 * box, n)
    return H, g, E, E @ x0, -box * np.ones(n), box * np.ones(n)


def reference(H, g, E, f, lb, ub):
    return qpsolvers.solve_qp(H, g, A=E, b=f, lb=lb, ub=ub, solver="proxqp", eps_abs=1e-12, eps_rel=0)


@pytest.mark.parametrize("backend", ["auto", "numpy"])
def test_exact_or_declined_and_warm_starts(backend):
    """Random QPs with active bounds (4 of 12 on average): every answer equals a general
    solver's; the fast path answers most (the rest go to a general solver), and a warm start
    from the working set on a nearby problem gives the cold answer."""
    answered = 0
    for seed in range(40):
        rng = np.random.default_rng(seed)
        H, g, E, f, lb, ub = problem(rng)
        box = EqualityBoxQP(len(g), backend=backend)
        x = box.solve(H, g, E, f, lb, ub)
        if x is None:
            continue
        answered += 1
        np.testing.assert_allclose(x, reference(H, g, E, f, lb, ub), atol=1e-7)
        g2 = g + 0.05 * rng.standard_normal(len(g))
        x2 = box.solve(H, g2, E, f, lb, ub)
        if x2 is not None:
            np.testing.assert_allclose(x2, reference(H, g2, E, f, lb, ub), atol=1e-7)
    assert answered >= 36


@pytest.mark.parametrize("backend", ["auto", "numpy"])
def test_dependent_consistent_rows_are_solved_inconsistent_ones_declined(backend):
    rng = np.random.default_rng(7)
    H, g, E, f, lb, ub = problem(rng)
    E2 = np.vstack([E, E[0] + E[1]])  # a dependent row ...
    x = EqualityBoxQP(len(g), backend=backend).solve(H, g, E2, np.r_[f, f[0] + f[1]], lb, ub)  # ... consistent
    np.testing.assert_allclose(x, reference(H, g, E, f, lb, ub), atol=1e-7)
    assert EqualityBoxQP(len(g), backend=backend).solve(H, g, E2, np.r_[f, f[0] + f[1] + 0.1], lb, ub) is None  # inconsistent


@pytest.mark.parametrize("backend", ["auto", "numpy"])
def test_infeasible_bounds_and_bad_hessian_are_declined(backend):
    rng = np.random.default_rng(8)
    H, g, E, f, lb, ub = problem(rng)
    assert EqualityBoxQP(len(g), backend=backend).solve(H, g, E, f + 10.0, lb, ub) is None  # rows out of the box
    assert EqualityBoxQP(len(g), backend=backend).solve(-H, g, E, f, lb, ub) is None  # not positive definite


@pytest.mark.parametrize("backend", ["auto", "numpy"])
def test_ill_conditioned_hessian_is_exact_or_declined(backend):
    """H = A'A + 1e-12 I with a 4-row A on 10 variables and no rows: H^-1 loses its digits;
    the stationarity check declines rather than return a wrong answer."""
    rng = np.random.default_rng(9)
    A = rng.standard_normal((4, 10))
    H, g = A.T @ A + 1e-12 * np.eye(10), -A.T @ rng.standard_normal(4)
    inf = np.full(10, np.inf)
    x = EqualityBoxQP(10, backend=backend).solve(H, g, np.zeros((0, 10)), np.zeros(0), -inf, inf)
    if x is not None:
        np.testing.assert_allclose(H @ x + g, 0.0, atol=1e-7)


@pytest.mark.parametrize("backend", ["auto", "numpy"])
def test_a_stale_working_set_does_not_stick(backend):
    rng = np.random.default_rng(10)
    H, g, E, f, lb, ub = problem(rng)
    box = EqualityBoxQP(len(g), backend=backend)
    box.side[:] = 1  # every variable "at its upper bound": inconsistent with the rows
    x = box.solve(H, g, E, f, lb, ub)
    np.testing.assert_allclose(x, reference(H, g, E, f, lb, ub), atol=1e-7)


@pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler")
def test_the_c_loop_agrees_with_the_numpy_loop():
    """The compiled loop and the numpy loop on the kernel's four problem families (active
    bounds, dependent rows, undone multi-bound additions, an ill-conditioned H), cold then
    warm: the same answers (to rounding) or the same refusals, the same working sets; every
    answer within the box and equal to a general solver's."""
    for case in range(40):
        rng = np.random.default_rng(100 + case)
        H, g, E, f, lb, ub = _k.problem(rng, case % 4)
        c, p = EqualityBoxQP(len(g), backend="c"), EqualityBoxQP(len(g), backend="numpy")
        for g_k in (g, g + 0.05 * rng.standard_normal(len(g))):
            xc, xp = c.solve(H, g_k, E, f, lb, ub), p.solve(H, g_k, E, f, lb, ub)
            assert (xc is None) == (xp is None)
            np.testing.assert_array_equal(c.side, p.side)
            if xc is not None:
                np.testing.assert_allclose(xc, xp, atol=1e-11)
                assert np.all(xc >= lb) and np.all(xc <= ub)
                if case % 4 != 3:  # (family 3: H too ill-conditioned for the reference's 1e-7)
                    np.testing.assert_allclose(xc, reference(H, g_k, E, f, lb, ub), atol=1e-7)


def test_a_bad_backend_is_named():
    with pytest.raises(InputError, match="backend"):
        EqualityBoxQP(3, backend="fortran")


class _WrongBuild:
    """A stand-in for the compiled library that runs the real loop, then breaks one thing:
    what the self-test has to catch before a build is kept."""

    def __init__(self, lib, fault):
        self.lib, self.fault = lib, fault

    def occtrl_box_solve(self, address):
        args = _k.BoxArgs.from_address(address)
        if self.fault == "refuses":
            return 0
        ok = self.lib.occtrl_box_solve(address)
        x = np.ctypeslib.as_array((ctypes.c_double * args.n).from_address(args.x))
        side = np.ctypeslib.as_array((ctypes.c_int8 * args.n).from_address(args.side))
        if self.fault == "accepts" and not ok:
            return 1  # an answer where the numpy loop declines
        if ok and self.fault == "moves":
            x[0] += 1e-6
        if ok and self.fault == "leaves_box":  # within the answer tolerance, outside the box
            ub = np.ctypeslib.as_array((ctypes.c_double * args.n).from_address(args.ub))
            at = np.flatnonzero(x == ub)
            x[at] += 1e-13
        if ok and self.fault == "working_set":
            side[-1] = 1 if side[-1] != 1 else 0
        return ok


@pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler")
def test_self_test_keeps_the_build_and_rejects_wrong_ones():
    from occtrl.qp.equality_box_qp import _kernel_lib, _self_test

    lib = _kernel_lib()
    assert lib is not None and _self_test(lib)
    for fault in ("refuses", "accepts", "moves", "leaves_box", "working_set"):
        assert not _self_test(_WrongBuild(lib, fault)), fault


@pytest.mark.parametrize("backend", ["auto", "numpy"])
@pytest.mark.parametrize("scale", [1e-6, 1e-7, 1e-8])
def test_stiff_schur_complement_against_the_kkt_system(backend, scale):
    """A diagonal H with one direction of curvature ``scale`` touched by the rows: S = E H^-1 E'
    has condition ~1/scale and the Cholesky solve may need its refinement step. No active
    bound: the answer is that of the dense KKT system (numpy's LU), to its accuracy, or None."""
    rng = np.random.default_rng(int(-np.log10(scale)))
    n, m = 6, 3
    H = np.diag([scale, 1.0, 2.0, 3.0, 4.0, 5.0])
    E = rng.standard_normal((m, n))
    f, g = E @ rng.uniform(-0.1, 0.1, n), rng.standard_normal(n)
    inf = np.full(n, np.inf)
    x = EqualityBoxQP(n, backend=backend).solve(H, g, E, f, -inf, inf)
    kkt = np.block([[H, E.T], [E, np.zeros((m, m))]])
    ref = np.linalg.solve(kkt, np.r_[-g, f])[:n]
    if x is None:  # declining is allowed where H^-1 keeps fewer than 8 digits
        assert scale < 1e-7
        return
    np.testing.assert_allclose(x, ref, rtol=1e-6, atol=1e-9 / scale)
    np.testing.assert_allclose(E @ x, f, atol=1e-6)


@pytest.mark.parametrize("backend", ["auto", "numpy"])
def test_without_rows_and_with_vanishing_bounds(backend):
    """No equality rows: the box-constrained minimiser (for a diagonal H: the clipped
    unconstrained one, a closed form); a bound of the working set that became infinite
    frees its variable."""
    rng = np.random.default_rng(11)
    n = 7
    d = rng.uniform(0.5, 2.0, n)
    H, g = np.diag(d), 2 * rng.standard_normal(n)
    lb, ub = -0.3 * np.ones(n), 0.3 * np.ones(n)
    box = EqualityBoxQP(n, backend=backend)
    none = np.zeros((0, n))
    x = box.solve(H, g, none, np.zeros(0), lb, ub)
    np.testing.assert_allclose(x, np.clip(-g / d, lb, ub), atol=1e-12)
    assert np.any(box.side != 0)
    inf = np.full(n, np.inf)
    x = box.solve(H, g, none, np.zeros(0), -inf, inf)  # warm working set, bounds gone
    np.testing.assert_allclose(x, -g / d, rtol=1e-12)
    np.testing.assert_array_equal(box.side, 0)
    # a full H with rows and one side of the box removed: against the general solver
    H2, g2, E, f, lb2, ub2 = problem(rng)
    ub2[::2] = np.inf
    np.testing.assert_allclose(EqualityBoxQP(len(g2), backend=backend).solve(H2, g2, E, f, lb2, ub2), reference(H2, g2, E, f, lb2, ub2), atol=1e-7)


@pytest.mark.parametrize("backend", ["auto", "numpy"])
def test_iteration_count_limit_and_reset(backend, monkeypatch):
    """A problem that takes 5 active-set iterations: max_iter=5 answers (in 5), max_iter=4
    gives up; a problem with no active bound takes 1; a working set of bounds that vanished
    is freed in one iteration (2 in all, no retry); reset() empties the working set."""
    if backend == "numpy":  # the numpy loop never enters the C one
        monkeypatch.setattr(EqualityBoxQP, "_solve_c", lambda *a, **k: pytest.fail("C loop called with backend='numpy'"))
    H, g, E, f, lb, ub = problem(np.random.default_rng(0))
    box = EqualityBoxQP(len(g), max_iter=5, backend=backend)
    np.testing.assert_allclose(box.solve(H, g, E, f, lb, ub), reference(H, g, E, f, lb, ub), atol=1e-7)
    assert box.iterations == 5 and box.side.any()
    assert EqualityBoxQP(len(g), max_iter=4, backend=backend).solve(H, g, E, f, lb, ub) is None
    box.reset()
    np.testing.assert_array_equal(box.side, 0)
    free = EqualityBoxQP(len(g), backend=backend)
    free.solve(H, 0 * g, E, 0 * f, lb, ub)
    assert free.iterations == 1 and not free.side.any()
    n = 7
    d = np.random.default_rng(11).uniform(0.5, 2.0, n)
    box = EqualityBoxQP(n, backend=backend)
    box.solve(np.diag(d), np.r_[5.0, -5.0, np.zeros(n - 2)], np.zeros((0, n)), np.zeros(0), -0.3 * np.ones(n), 0.3 * np.ones(n))
    assert box.side[0] == -1 and box.side[1] == 1
    inf = np.full(n, np.inf)
    box.solve(np.diag(d), np.r_[5.0, -5.0, np.zeros(n - 2)], np.zeros((0, n)), np.zeros(0), -inf, inf)
    assert box.iterations == 2 and not box.side.any()
