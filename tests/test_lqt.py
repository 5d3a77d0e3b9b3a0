import numpy as np
import pytest

import occtrl as oc
from occtrl.control import Integrator, LinearSystem, Reference, _riccati, augmented_precision, lifted, lqt
from occtrl.exceptions import InputError

METHODS = ("recursive", "batch", "augmented")


def random_reference(rng, T, n, rank=None):
    L = rng.normal(size=(T, n, rank or n))
    return Reference(rng.normal(size=(T, n)), L @ np.swapaxes(L, 1, 2))


def rel(a, b):
    return np.abs(a - b).max() / max(np.abs(b).max(), 1e-300)


def dense_batch(system, ref, R, x0):
    """Eq. (50)-(52) with dense lifted matrices: the textbook form, independent of our solvers."""
    T, n, m = ref.T, system.n, system.m
    Sx, Su = (S.toarray() for S in lifted(system, T))
    Qs = np.zeros((T * n, T * n))
    for t in range(T):
        Qs[t * n : (t + 1) * n, t * n : (t + 1) * n] = ref.Q[t]
    Rs = np.kron(np.eye(T - 1), R) if np.ndim(R) == 2 else np.kron(np.eye(T - 1), R * np.eye(m))
    H = Su.T @ Qs @ Su + Rs
    u = np.linalg.solve(H, Su.T @ Qs @ (ref.mu.reshape(-1) - Sx @ x0))
    cov_u = np.linalg.inv(H)
    return (Sx @ x0 + Su @ u).reshape(T, n), u.reshape(T - 1, m), cov_u, Su @ cov_u @ Su.T


@pytest.fixture(scope="module")
def double_integrator():
    return Integrator(dim=2, order=2, dt=0.01)


def test_methods_agree_full_precisions(double_integrator):
    rng = np.random.default_rng(0)
    for T in (2, 3, 60):
        ref = random_reference(rng, T, 4)
        x0 = rng.normal(size=4)
        sols = [lqt(double_integrator, ref, R=1e-3, x0=x0, method=m) for m in METHODS]
        sols.append(lqt(double_integrator, ref, R=1e-3, x0=x0, backend="numpy"))
        for s in sols[1:]:
            assert rel(s.x, sols[0].x) < 1e-8 and rel(s.u, sols[0].u) < 1e-8, s.method


def test_methods_agree_via_points(double_integrator):
    points = {20: ([1.0, -2.0], 1.0), 50: ([0.5, 0.3], np.diag([1.0, 10.0])), -1: ([2.0, 2.0], 1.0)}
    ref = Reference.via_points(80, points)
    ref = ref.embed(4, [0, 1])
    for R in (1e-6, np.diag([1e-4, 1e-3])):
        sols = [lqt(double_integrator, ref, R=R, x0=np.array([0.0, 0.0, 1.0, 0.0]), method=m) for m in METHODS]
        for s in sols[1:]:
            assert rel(s.x, sols[0].x) < 1e-8 and rel(s.u, sols[0].u) < 1e-8, s.method


def test_matches_dense_textbook_batch_and_covariances():
    rng = np.random.default_rng(1)
    system = Integrator(dim=2, order=3, dt=0.05)  # n = 6, m = 2
    ref = random_reference(rng, 25, 6, rank=2)  # singular (rank-2) precisions
    x0 = rng.normal(size=6)
    R = np.array([[2e-3, 5e-4], [5e-4, 1e-3]])
    x, u, cov_u, cov_x = dense_batch(system, ref, R, x0)
    for m in METHODS:
        s = lqt(system, ref, R=R, x0=x0, method=m)
        assert rel(s.x, x) < 1e-8 and rel(s.u, u) < 1e-8, m
    s = lqt(system, ref, R=R, x0=x0, method="batch")
    assert rel(s.cov_u, cov_u) < 1e-8
    assert rel(s.covariances(sigma=2.0)[1], 2.0 * cov_x) < 1e-8


def test_time_varying_system_and_stepwise_R():
    rng = np.random.default_rng(2)
    T, n, m = 30, 3, 2
    A = np.eye(n) + 0.1 * rng.normal(size=(T - 1, n, n))
    B = rng.normal(size=(T - 1, n, m))
    system = LinearSystem(A, B)
    ref = random_reference(rng, T, n)
    L = rng.normal(size=(T - 1, m, m))
    R = L @ np.swapaxes(L, 1, 2) + 0.1 * np.eye(m)
    x0 = rng.normal(size=n)
    sols = [lqt(system, ref, R=R, x0=x0, method=me) for me in METHODS]
    for s in sols[1:]:
        assert rel(s.x, sols[0].x) < 1e-8 and rel(s.u, sols[0].u) < 1e-8
    np.testing.assert_allclose(system.simulate(x0, sols[0].u), sols[0].x, atol=1e-12)


def test_via_point_double_integrator_passes_within_1e4(double_integrator):
    ref = Reference.via_points(100, {50: ([2.0, 5.0], np.eye(2)), 99: ([3.0, 1.0], np.eye(2))})
    ref = ref.embed(4, double_integrator.position_dims())
    for m in METHODS:
        s = lqt(double_integrator, ref, R=1e-9 * np.eye(2), x0=np.zeros(4), method=m)
        assert np.linalg.norm(s.x[50, :2] - [2.0, 5.0]) < 1e-4, m
        assert np.linalg.norm(s.x[99, :2] - [3.0, 1.0]) < 1e-4, m


def test_position_reference_needs_explicit_embedding(double_integrator):
    ref = Reference.via_points(40, {-1: ([1.0, 1.0], 1.0)})
    with pytest.raises(InputError, match=r"embed\(4, system.position_dims\(\)\)"):
        lqt(double_integrator, ref, R=1e-4, x0=np.zeros(4))
    sol = lqt(double_integrator, ref.embed(4, double_integrator.position_dims()), R=1e-8, x0=np.zeros(4))
    assert np.linalg.norm(sol.x[-1, :2] - 1.0) < 1e-2
    with pytest.warns(UserWarning, match="dt"):
        lqt(double_integrator, Reference(sol.reference.mu, sol.reference.Q, dt=0.02), R=1e-4, x0=np.zeros(4))


def test_rollout_from_perturbed_start_is_optimal(double_integrator):
    rng = np.random.default_rng(3)
    ref = random_reference(rng, 50, 4)
    x0 = rng.normal(size=4)
    x1 = x0 + 0.3 * rng.normal(size=4)
    fresh = lqt(double_integrator, ref, R=1e-2, x0=x1, method="batch")
    for m in METHODS:
        x, u = lqt(double_integrator, ref, R=1e-2, x0=x0, method=m).rollout(x1)
        assert rel(x, fresh.x) < 1e-8 and rel(u, fresh.u) < 1e-8, m
    # step-by-step feedback from the perturbed start reproduces the same trajectory
    sol = lqt(double_integrator, ref, R=1e-2, x0=x0)
    x = x1.copy()
    for t in range(49):
        x = double_integrator.A @ x + double_integrator.B @ sol(t, x)
    np.testing.assert_allclose(x, fresh.x[-1], rtol=1e-8)
    with pytest.raises(InputError, match="step 49"):
        sol(49, x)
    # batched starts
    starts = np.stack([x0, x1])
    xs, us = lqt(double_integrator, ref, R=1e-2, x0=x0).rollout(starts)
    assert xs.shape == (2, 50, 4) and rel(xs[1], fresh.x) < 1e-8


def test_value_function_and_feedforward(double_integrator):
    rng = np.random.default_rng(4)
    ref = random_reference(rng, 40, 4)
    x0, x1 = rng.normal(size=(2, 4))
    s0 = lqt(double_integrator, ref, R=1e-2, x0=x0)
    s1 = lqt(double_integrator, ref, R=1e-2, x0=x1)
    # V_0(x) = x'P_0 x - 2 p_0'x + c  =>  cost difference between two starts
    V = lambda x: x @ s0.P[0] @ x - 2 * s0.p[0] @ x  # noqa: E731
    np.testing.assert_allclose(s1.cost() - s0.cost(), V(x1) - V(x0), rtol=1e-9)
    # the chapter's form u_t = K_t (mu_t - x_t) + f_t (eq. 55)
    u = np.einsum("tij,tj->ti", s0.K, ref.mu[:-1] - s0.x[:-1]) + s0.feedforward
    np.testing.assert_allclose(u, s0.u, atol=1e-10)


def test_optimal_cost_is_a_minimum(double_integrator):
    rng = np.random.default_rng(5)
    ref = random_reference(rng, 30, 4)
    x0 = rng.normal(size=4)
    s = lqt(double_integrator, ref, R=1e-2, x0=x0)
    for _ in range(5):
        u = s.u + 1e-3 * rng.normal(size=s.u.shape)
        assert s.cost(double_integrator.simulate(x0, u), u) > s.cost()


def test_augmented_precision_is_eq59():
    rng = np.random.default_rng(6)
    ref = random_reference(rng, 5, 3)
    Qa = augmented_precision(ref.Q, ref.mu)
    for t in range(5):
        mu = ref.mu[t][:, None]
        M = np.block([[np.linalg.inv(ref.Q[t]) + mu @ mu.T, mu], [mu.T, np.ones((1, 1))]])
        np.testing.assert_allclose(Qa[t], np.linalg.inv(M), rtol=1e-7, atol=1e-9)


def test_lifted_matches_simulation():
    rng = np.random.default_rng(7)
    system = Integrator(dim=3, order=2, dt=0.1)
    Sx, Su = lifted(system, 12)
    x0, u = rng.normal(size=6), rng.normal(size=(11, 3))
    np.testing.assert_allclose((Sx @ x0 + Su @ u.reshape(-1)).reshape(12, 6), system.simulate(x0, u), atol=1e-12)


def test_sample_statistics(double_integrator):
    ref = Reference.via_points(30, {10: ([1.0, 0.0], 100.0), -1: ([0.0, 1.0], 100.0)}).embed(4, [0, 1])
    s = lqt(double_integrator, ref, R=1.0, x0=np.zeros(4), method="batch")
    xs, us = s.sample(4000, random_state=0)
    assert xs.shape == (4000, 30, 4) and us.shape == (4000, 29, 2)
    np.testing.assert_array_equal(xs[:, 0], np.zeros((4000, 4)))
    # sample mean and covariance of the controls match (u_hat, Sigma^u) within Monte Carlo error
    sd = np.sqrt(np.diag(s.cov_u))
    assert np.all(np.abs(us.mean(0).reshape(-1) - s.u.reshape(-1)) < 5 * sd / np.sqrt(4000))
    emp = np.cov(us.reshape(4000, -1).T)
    assert np.abs(emp - s.cov_u).max() < 0.15 * np.abs(s.cov_u).max()
    # the state marginal follows eq. (52)
    var_x = xs[:, 10, 0].var()
    assert abs(var_x - s.cov_x[40, 40]) < 0.15 * s.cov_x[40, 40]


def test_numpy_and_c_kernels_agree():
    if not _riccati.kernel_available():
        pytest.skip("no C compiler: only the numpy loop is available")
    rng = np.random.default_rng(8)
    system = Integrator(dim=2, order=2, dt=0.01)
    ref = random_reference(rng, 70, 4)
    a = lqt(system, ref, R=1e-3, x0=np.ones(4), backend="c")
    b = lqt(system, ref, R=1e-3, x0=np.ones(4), backend="numpy")
    assert a.backend == "c" and b.backend == "numpy"
    for name in ("x", "u", "K", "k", "P", "p"):
        assert rel(getattr(a, name), getattr(b, name)) < 1e-12, name


def test_inputs_not_modified(double_integrator):
    rng = np.random.default_rng(9)
    mu, L = rng.normal(size=(20, 4)), rng.normal(size=(20, 4, 4))
    ref = Reference(mu, L @ np.swapaxes(L, 1, 2))
    x0, R = rng.normal(size=4), np.diag([1e-2, 2e-2])
    x0c, Rc = x0.copy(), R.copy()
    for m in METHODS:
        lqt(double_integrator, ref, R=R, x0=x0, method=m)
    np.testing.assert_array_equal(x0, x0c)
    np.testing.assert_array_equal(R, Rc)


def test_bad_inputs(double_integrator):
    ref = Reference.via_points(20, {-1: (np.ones(4), 1.0)})
    x0 = np.zeros(4)
    with pytest.raises(InputError, match="dimension 3"):
        lqt(double_integrator, Reference.via_points(20, {-1: (np.ones(3), 1.0)}), R=1.0, x0=x0)
    with pytest.raises(InputError, match="embed"):
        lqt(LinearSystem(np.eye(4), np.ones((4, 1))), Reference.via_points(20, {-1: (np.ones(2), 1.0)}), R=1.0, x0=x0)
    with pytest.raises(InputError, match="positive definite"):
        lqt(double_integrator, ref, R=0.0, x0=x0)
    with pytest.raises(InputError, match="positive definite"):
        lqt(double_integrator, ref, R=np.diag([1.0, -1e-3]), x0=x0)
    Rs = np.broadcast_to(np.eye(2), (19, 2, 2)).copy()
    Rs[7] = np.diag([1.0, 0.0])
    with pytest.raises(InputError, match="step 7"):
        lqt(double_integrator, ref, R=Rs, x0=x0)
    with pytest.raises(InputError, match="symmetric"):
        lqt(double_integrator, ref, R=np.array([[1.0, 0.5], [0.0, 1.0]]), x0=x0)
    with pytest.raises(InputError, match="R: expected"):
        lqt(double_integrator, ref, R=np.eye(3), x0=x0)
    with pytest.raises(InputError, match="dimension 2"):
        lqt(double_integrator, ref, R=1.0, x0=np.array([0.0, 0.0, np.nan, 0.0]))
    with pytest.raises(InputError, match="x0"):
        lqt(double_integrator, ref, R=1.0, x0=np.zeros(3))
    with pytest.raises(InputError, match="method"):
        lqt(double_integrator, ref, R=1.0, x0=x0, method="riccati")
    Q = np.broadcast_to(np.eye(4), (20, 4, 4)).copy()
    Q[5] = -np.eye(4)
    with pytest.raises(InputError, match="step 5"):
        lqt(double_integrator, Reference(np.zeros((20, 4)), Q), R=1.0, x0=x0)
    with pytest.raises(InputError, match="batch"):
        _ = lqt(double_integrator, ref, R=1.0, x0=x0).cov_u
    with pytest.raises(InputError, match="open loop"):
        _ = lqt(double_integrator, ref, R=1.0, x0=x0, method="batch").feedforward


def test_public_entry_point():
    system = oc.control.Integrator(dim=2, order=2, dt=0.01)
    ref = Reference.via_points(30, {-1: (np.ones(4), 1.0)})
    sol = oc.control.lqt(system, ref, R=1e-3, x0=np.zeros(4), method="recursive")
    assert sol.x.shape == (30, 4) and sol.u.shape == (29, 2) and sol.K.shape == (29, 2, 4)
    assert "recursive" in repr(sol)


def test_hsmm_like_reference_pipeline():
    # the main pipeline: a piecewise-constant reference over [x, dx] with full covariances
    rng = np.random.default_rng(10)
    system = oc.control.Integrator(dim=2, order=2, dt=0.01)
    K, T = 5, 200
    states = np.repeat(np.arange(K), T // K)
    means = rng.normal(size=(K, 4))
    L = 0.1 * rng.normal(size=(K, 4, 4))
    covs = L @ np.swapaxes(L, 1, 2) + 1e-3 * np.eye(4)
    ref = Reference.from_covariances(means[states], covs[states], states=states, dt=0.01)
    x0 = means[0] + 0.05 * rng.normal(size=4)
    sols = [oc.control.lqt(system, ref, R=1e-2, x0=x0, method=m) for m in METHODS]
    for s in sols[1:]:
        assert rel(s.x, sols[0].x) < 1e-8 and rel(s.u, sols[0].u) < 1e-8
    # five reproductions from perturbed starts converge to the same end segment
    xs, us = sols[0].rollout(x0 + 0.1 * rng.normal(size=(5, 4)))
    assert xs.shape == (5, T, 4) and np.isfinite(xs).all()
    spread_start = np.ptp(xs[:, 0, :2], axis=0).max()
    spread_end = np.ptp(xs[:, -1, :2], axis=0).max()
    assert spread_end < 0.5 * spread_start  # feedback pulls perturbed starts together


@pytest.mark.parametrize("n, m", [(1, 1), (3, 1), (2, 3), (7, 4)])
def test_methods_agree_any_shape(n, m):
    rng = np.random.default_rng(n * 10 + m)
    T = 25
    system = LinearSystem(np.eye(n) + 0.1 * rng.normal(size=(n, n)), rng.normal(size=(n, m)))
    ref = random_reference(rng, T, n)
    x0 = rng.normal(size=n)
    L = rng.normal(size=(m, m))
    R = L @ L.T + 0.1 * np.eye(m)
    sols = [lqt(system, ref, R=R, x0=x0, method=me) for me in METHODS]
    sols.append(lqt(system, ref, R=R, x0=x0, backend="numpy"))
    for s in sols[1:]:
        assert rel(s.x, sols[0].x) < 1e-8 and rel(s.u, sols[0].u) < 1e-8, s.method


def test_solution_arrays_are_read_only_and_covariances_cached(double_integrator):
    rng = np.random.default_rng(10)
    ref = random_reference(rng, 12, 4)
    for m in METHODS:
        s = lqt(double_integrator, ref, R=1e-2, x0=np.zeros(4), method=m)
        for name in ("x", "u", "R", "K", "k", "P", "p", "K_augmented"):
            value = getattr(s, name)
            assert value is None or not value.flags.writeable, (m, name)
    s = lqt(double_integrator, ref, R=1e-2, x0=np.zeros(4), method="batch")
    assert s.cov_u is s.cov_u and s.cov_x is s.cov_x  # computed once
    assert not s.cov_u.flags.writeable and not s.cov_x.flags.writeable
    assert all(a is b or np.array_equal(a, b) for a, b in zip(s.covariances(), (s.cov_u, s.cov_x)))  # sigma = 1
    cu, cx = s.covariances(sigma=0.5)
    np.testing.assert_allclose(cu, 0.5 * s.cov_u, rtol=1e-15)
    np.testing.assert_allclose(cx, 0.5 * s.cov_x, rtol=1e-15)


def test_policy_steps_count_from_the_end(double_integrator):
    rng = np.random.default_rng(11)
    s = lqt(double_integrator, random_reference(rng, 10, 4), R=1e-2, x0=np.zeros(4))
    x = rng.normal(size=4)
    np.testing.assert_array_equal(s(-9, x), s(0, x))  # -(T-1) is step 0
    np.testing.assert_array_equal(s(-1, x), s(8, x))
    for bad in (9, -10):
        with pytest.raises(InputError, match=rf"^LQT policy: step {bad} outside 0 \.\. 8$"):
            s(bad, x)
    with pytest.raises(InputError, match="^the feedback policy: the batch solution is open loop"):
        lqt(double_integrator, random_reference(rng, 10, 4), R=1e-2, x0=np.zeros(4), method="batch")(0, x)


def test_cost_with_stepwise_R_is_the_sum_of_eq47():
    rng = np.random.default_rng(12)
    T, n, m = 8, 3, 2
    system = LinearSystem(np.eye(n) + 0.1 * rng.normal(size=(n, n)), rng.normal(size=(n, m)))
    ref = random_reference(rng, T, n)
    L = rng.normal(size=(T - 1, m, m))
    R = L @ np.swapaxes(L, 1, 2) + 0.1 * np.eye(m)
    s = lqt(system, ref, R=R, x0=rng.normal(size=n))
    x, u = rng.normal(size=(T, n)), rng.normal(size=(T - 1, m))
    e = ref.mu - x
    expect = sum(e[t] @ ref.Q[t] @ e[t] for t in range(T)) + sum(u[t] @ R[t] @ u[t] for t in range(T - 1))
    np.testing.assert_allclose(s.cost(x, u), expect, rtol=1e-12)


def test_rollout_shapes_and_bad_starts():
    # time-varying system: the recursive policy's rollout equals the batch re-solve, for one
    # start (T, n) and for a batch (N, T, n)
    rng = np.random.default_rng(13)
    T, n, m = 15, 3, 2
    system = LinearSystem(np.eye(n) + 0.1 * rng.normal(size=(T - 1, n, n)), rng.normal(size=(T - 1, n, m)))
    ref = random_reference(rng, T, n)
    x0, starts = rng.normal(size=n), rng.normal(size=(2, n))
    rec, bat = (lqt(system, ref, R=1e-2, x0=x0, method=me) for me in ("recursive", "batch"))
    for s in (rec, bat):
        x, u = s.rollout(starts[0])
        assert x.shape == (T, n) and u.shape == (T - 1, m)
        np.testing.assert_allclose(x, lqt(system, ref, R=1e-2, x0=starts[0], method="batch").x, rtol=1e-8, atol=1e-10)
        xs, us = s.rollout(starts)
        assert xs.shape == (2, T, n) and us.shape == (2, T - 1, m)
        np.testing.assert_allclose(xs[0], x, rtol=1e-8, atol=1e-10)
    for bad, match in [(np.zeros((2, 2, n)), r"^x0: expected shape \(3,\) or \(N, 3\)"), (np.array([0.0, np.nan, 0.0]), "^x0: non-finite"),
                       ("abc", "^x0: cannot be read")]:
        with pytest.raises(InputError, match=match):
            rec.rollout(bad)


def test_sample_seed_and_zero_sigma(double_integrator):
    ref = Reference.via_points(12, {-1: ([1.0, 0.0], 10.0)}).embed(4, [0, 1])
    s = lqt(double_integrator, ref, R=1.0, x0=np.zeros(4), method="batch")
    a, b = s.sample(3, random_state=5), s.sample(3, random_state=5)
    np.testing.assert_array_equal(a[1], b[1])
    assert not np.array_equal(a[1], s.sample(3, random_state=6)[1])
    xs, us = s.sample(2, sigma=0.0, random_state=0)  # no spread: the optimum itself
    np.testing.assert_array_equal(us, np.broadcast_to(s.u, us.shape))
    np.testing.assert_allclose(xs, np.broadcast_to(s.x, xs.shape), atol=1e-12)


def test_solution_fields_per_method(double_integrator):
    rng = np.random.default_rng(14)
    ref = random_reference(rng, 15, 4)
    R = np.diag([1e-2, 2e-2])
    x0 = rng.normal(size=4)
    rec, bat, aug = (lqt(double_integrator, ref, R=R, x0=x0, method=m) for m in METHODS)
    for s, name in zip((rec, bat, aug), METHODS):
        assert s.method == name and s.reference is ref and s.system is double_integrator
        np.testing.assert_array_equal(s.R, R)
    assert bat.backend == "banded" and rec.backend in ("c", "numpy") and aug.backend == rec.backend
    assert aug.P.shape == (15, 5, 5) and aug.K_augmented.shape == (14, 2, 5)
    # eq. (62)-(63): u_t = -K~_t [x_t; 1]; the augmented value matrix holds the recursive
    # P and -p, and (the cost's constant dropped) P~[n, n] = p' P^-1 p
    xa = np.concatenate([aug.x[:-1], np.ones((14, 1))], axis=1)
    np.testing.assert_allclose(-np.einsum("tij,tj->ti", aug.K_augmented, xa), aug.u, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(aug.P[:, :4, :4], rec.P, rtol=1e-8, atol=1e-8 * np.abs(rec.P).max())
    np.testing.assert_allclose(-aug.P[:, :4, 4], rec.p, rtol=1e-8, atol=1e-8 * np.abs(rec.p).max())
    for t in range(13):
        np.testing.assert_allclose(aug.P[t, 4, 4], rec.p[t] @ np.linalg.solve(rec.P[t], rec.p[t]), rtol=1e-7)


def test_numpy_backend_reaches_every_kernel_call(double_integrator, monkeypatch):
    # backend="numpy" must keep the factor, the pass and the rollout off the C kernel
    def no_c(*args, **kwargs):
        raise AssertionError("the C kernel was called with backend='numpy'")

    for name in ("_psd_factor_c", "_riccati_c", "_rollout_c"):
        monkeypatch.setattr(_riccati, name, no_c)
    rng = np.random.default_rng(15)
    ref = random_reference(rng, 12, 4)
    for m in ("recursive", "augmented"):
        s = lqt(double_integrator, ref, R=1e-2, x0=np.ones(4), method=m, backend="numpy")
        assert s.backend == "numpy"


def test_control_weight_checks_are_relative():
    m, T = 2, 6
    base = np.array([[1.0, 0.2], [0.2, 1.0]])
    from occtrl.control.lqt import control_weights

    off = np.array([[0.0, 1.0], [0.0, 0.0]])
    with pytest.raises(InputError, match="^R is not symmetric"):
        control_weights(base + 1.5e-10 * off, m, T)  # above 1e-10 x max(1, |R|) = 1e-10
    control_weights(100 * base + 5e-9 * off, m, T)  # below 1e-10 x 100: accepted
    Rs = np.broadcast_to(base, (T - 1, m, m)).copy()
    Rs[1] *= 100.0
    Rs[1] += 5e-9 * off  # step 1 scaled by 100: its own tolerance 1e-8
    np.testing.assert_allclose(control_weights(Rs, m, T)[1], 0.5 * (Rs[1] + Rs[1].T), rtol=1e-15)
    Rs[3] += 1.5e-10 * off  # step 3 at scale 1: above its tolerance 1e-10
    with pytest.raises(InputError, match="step 3"):
        control_weights(Rs, m, T)
    with pytest.raises(InputError, match=r"^R: non-finite value \(nan\) at sample 0, dimension 3$"):
        control_weights(np.array([[1.0, 0.0], [0.0, np.nan]]), m, T)
    with pytest.raises(InputError, match="^R: cannot be read"):
        control_weights("abc", m, T)


def test_start_is_named(double_integrator):
    ref = Reference.via_points(10, {-1: (np.ones(4), 1.0)})
    with pytest.raises(InputError, match="^x0: cannot be read"):
        lqt(double_integrator, ref, R=1.0, x0="abc")
