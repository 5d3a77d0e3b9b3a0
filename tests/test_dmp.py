"""Discrete DMP (eq. 11-12): reproduction of LASA Snake, goals, scaling, integrator, errors."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import occtrl as oc
from occtrl.data import Demo
from occtrl.exceptions import InputError
from occtrl.models.dmp import DMP

SNAKE = oc.data.lasa("Snake")


@pytest.fixture(scope="module")
def dmp():
    return DMP(n_basis=50).fit(SNAKE[:1])


def _rmse(a, b):
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))))


def _min_jerk(T=400, start=(0.0, 0.0), goal=(10.0, 5.0), duration=2.0):
    t = np.linspace(0, duration, T)
    u = t / duration
    p = 10 * u**3 - 15 * u**4 + 6 * u**5
    x = np.asarray(start) + p[:, None] * (np.asarray(goal) - np.asarray(start))
    return Demo(t, x)


def test_reproduces_snake_demo0(dmp):
    y = dmp.rollout(T=1000)
    assert y.shape == (1000, 2)
    assert _rmse(y, SNAKE[0].x) <= 0.75  # mm


def test_global_regression_is_tighter_than_lwr():
    y = DMP(n_basis=50, regression="global").fit(SNAKE[:1]).rollout(T=1000)
    assert _rmse(y, SNAKE[0].x) <= 0.05
    y_lwr = DMP(n_basis=50, regression="lwr").fit(SNAKE[:1]).rollout(T=1000)
    assert _rmse(y_lwr, SNAKE[0].x) > 5 * _rmse(y, SNAKE[0].x)


@pytest.mark.parametrize("regression", ["global", "lwr"])
def test_ends_at_the_goal_at_the_end_of_the_movement(regression):
    # issue 15 item 18: rolled out for the demo's duration, the DMP is at the demo's goal and
    # at a moved goal (before: 0.77 / 0.86 mm off; movement-primitives: 0.009 mm)
    m = DMP(n_basis=50, regression=regression).fit(SNAKE[:1])
    d = SNAKE[0]
    for goal in (d.x[-1], d.x[-1] + np.array([5.0, -5.0])):
        r = m.rollout(T=d.T, goal=goal, full=True)
        assert r.t[-1] == pytest.approx(d.duration)
        np.testing.assert_allclose(r.x[-1], goal, atol=1e-6)  # mm
        # and the forcing has vanished there: the acceleration is the spring-damper's alone
        f_end = m.forcing_term(r.s[-1:])[0]
        np.testing.assert_allclose(f_end, 0.0, atol=1e-9 * np.abs(m.forcing_term(r.s)).max())


def test_after_the_movement_the_spring_damper_alone_settles(dmp):
    # closed form of the critically damped attractor from the state at tau (no forcing after
    # tau): x(t) = g + (e + (v + w e) u) exp(-w u), u = t - tau, w = sqrt(kp) / tau
    d = SNAKE[0]
    r = dmp.rollout(T=3 * d.T - 2, duration=3 * d.duration, full=True)
    k = d.T - 1
    assert r.t[k] == pytest.approx(d.duration)
    w = np.sqrt(dmp.stiffness) / dmp.tau_
    assert dmp.damping == pytest.approx(2 * np.sqrt(dmp.stiffness))
    e, v = r.x[k] - dmp.goal_, r.dx[k]
    u = (r.t[k:] - r.t[k])[:, None]
    x_cf = dmp.goal_ + (e + (v + w * e) * u) * np.exp(-w * u)
    np.testing.assert_allclose(r.x[k:], x_cf, atol=1e-9)
    assert np.linalg.norm(r.x[-1] - dmp.goal_) < 1e-6 and np.linalg.norm(r.dx[-1]) < 1e-5


def test_end_rest_converges_at_tau_and_free_is_the_plain_regression():
    d = SNAKE[0]
    rest = DMP(n_basis=50).fit(SNAKE[:1], end="rest").rollout(T=d.T, full=True)
    np.testing.assert_allclose(rest.x[-1], d.x[-1], atol=1e-6)
    np.testing.assert_allclose(rest.dx[-1], 0.0, atol=1e-6)  # mm/s: converged at tau
    assert _rmse(rest.x, d.x) < 1.0  # the demo arrives at 6.7 mm/s: its end is bent
    # "free": the unconstrained least squares on the blended design, solved here by lstsq
    free = DMP(n_basis=50).fit(SNAKE[:1], end="free")
    tau = d.duration
    dx, ddx = d.derivative(1, given=False) * tau, d.derivative(2, given=False) * tau**2
    a = d.x[-1] - d.x[0]
    f = (ddx - free.stiffness * (d.x[-1] - d.x) + free.damping * dx) / a
    s = free.phase(d.t - d.t[0])
    Psi = free.basis(s) * s[:, None]
    F = np.linalg.lstsq(Psi, f, rcond=None)[0]
    np.testing.assert_allclose(free.forcing_term(s), Psi @ F, atol=1e-6 * np.abs(f).max())
    with pytest.raises(InputError, match="end must be"):
        DMP(n_basis=5).fit(SNAKE[:1], end="stop")
    with pytest.raises(InputError, match="3 end constraints"):
        DMP(n_basis=3).fit(SNAKE[:1], end="rest")


PEER_SHAPES = ["Snake", "Sharpc", "Angle", "GShape", "Leaf_1", "JShape", "Khamesh", "Sine"]


@pytest.mark.parametrize("shape", PEER_SHAPES)
def test_at_least_as_accurate_as_movement_primitives(shape):
    # issue 15 item 18: same demo, same basis count (50 per dimension), same duration
    from movement_primitives.dmp import DMP as PeerDMP

    d = oc.data.lasa(shape)[0]
    peer = PeerDMP(n_dims=2, execution_time=float(d.t[-1] - d.t[0]), dt=float(d.t[1] - d.t[0]), n_weights_per_dim=50)
    peer.imitate(d.t - d.t[0], d.x.copy())
    peer.configure(start_y=d.x[0], goal_y=d.x[-1])
    yp = peer.open_loop()[1][: d.T]  # the peer's sample T - 1 is at t = tau
    y = DMP(n_basis=50).fit(oc.data.lasa(shape)[:1]).rollout(T=d.T)
    assert _rmse(y, d.x) <= _rmse(yp, d.x)
    assert np.linalg.norm(y[-1] - d.x[-1]) <= np.linalg.norm(yp[-1] - d.x[-1])


def test_converges_to_new_goal(dmp):
    # the Snake demo reaches its goal still moving (6.8 mm/s): the DMP does the same, swings
    # past and settles on the attractor once the phase has decayed
    g = np.array([-5.0, 8.0])
    y = dmp.rollout(T=3000, goal=g, duration=4.0 * dmp.tau_)
    np.testing.assert_allclose(y[-1], g, atol=1e-3)
    dist = np.linalg.norm(y - g, axis=1)
    assert dist[-750:].max() < 0.05


def test_spatial_scaling_is_the_demo_scaled_about_its_start(dmp):
    # amplitude scaling (section 3.3): x <- (x - x0) / (g - x0), per dimension
    x0, g = np.array([10.0, -3.0]), np.array([40.0, 20.0])
    y = dmp.rollout(T=1000, start=x0, goal=g)
    ref = dmp.rollout(T=1000)
    c = (g - x0) / (dmp.goal_ - dmp.start_)
    np.testing.assert_allclose(y, x0 + c * (ref - dmp.start_), atol=1e-9)


@pytest.mark.parametrize("fraction", [0.2, 0.5, 0.8])
def test_no_overshoot_of_a_goal_between_start_and_goal(fraction):
    demo = _min_jerk()
    m = DMP(n_basis=30).fit([demo])
    g = demo.x[0] + fraction * (demo.x[-1] - demo.x[0])
    y = m.rollout(T=800, goal=g, duration=2.0 * m.tau_)
    e = (g - demo.x[0]) / np.linalg.norm(g - demo.x[0])
    past = (y - g) @ e  # signed distance beyond the goal along the motion
    assert past.max() <= 0.05 * np.linalg.norm(g - demo.x[0])
    np.testing.assert_allclose(y[-1], g, atol=1e-3 * np.linalg.norm(g - demo.x[0]))


def test_integrator_matches_adaptive_ode_solution(dmp):
    # eq. (11) integrated by scipy at tight tolerance, forcing evaluated continuously
    r = dmp.rollout(T=1000, full=True)
    tau, kp, kv, g, x0, a = dmp.tau_, dmp.stiffness, dmp.damping, dmp.goal_, dmp.start_, dmp.goal_ - dmp.start_

    def rhs(t, y):
        x, v = y[:2], y[2:]
        f = dmp.forcing_term(dmp.phase(np.array([t])))[0]
        return np.concatenate([v, (kp * (g - x) - kv * tau * v + a * f) / tau**2])

    v0 = r.dx[0]
    sol = solve_ivp(rhs, (0, r.t[-1]), np.concatenate([x0, v0]), t_eval=r.t, rtol=1e-10, atol=1e-10, method="DOP853")
    assert np.abs(sol.y[:2].T - r.x).max() < 2e-3  # mm: only the forcing's linear interpolation differs


def test_temporal_scaling(dmp):
    r1 = dmp.rollout(T=500, full=True)
    r2 = dmp.rollout(T=500, tau=3.0 * dmp.tau_, full=True)
    np.testing.assert_allclose(r2.x, r1.x, atol=1e-9)
    np.testing.assert_allclose(r2.dx, r1.dx / 3.0, atol=1e-9)
    np.testing.assert_allclose(r2.t, 3.0 * r1.t)


def test_velocities_are_derivatives_of_positions(dmp):
    r = dmp.rollout(T=4000, full=True)
    fd = np.gradient(r.x, r.t, axis=0)
    assert np.abs(fd[5:-5] - r.dx[5:-5]).max() < 1e-2 * np.abs(r.dx).max()


def test_phase_stopping_waits_while_held(dmp):
    hold = dmp.rollout(T=500)[150].copy()

    def held(k, x):  # the robot is stuck at `hold` during steps 150..299
        return hold if 150 <= k < 300 else x

    kw = dict(T=1500, duration=3.0 * dmp.tau_, full=True)
    r = dmp.rollout(disturbance=held, phase_stop_gain=10.0, **kw)
    free = dmp.rollout(**kw)
    # without disturbance the sequential path equals the filter
    same = dmp.rollout(disturbance=lambda k, x: x, phase_stop_gain=10.0, **kw)
    np.testing.assert_allclose(same.x, free.x, atol=1e-8)
    # the phase (nearly) stops while held, then the movement completes at the goal
    assert r.s[160] - r.s[299] < 0.1 * (free.s[160] - free.s[299])
    np.testing.assert_allclose(r.x[-1], dmp.goal_, atol=0.05)
    # and it is the free movement, re-timed: same positions at the same phase
    i = np.searchsorted(-free.s, -r.s[::50])
    assert np.abs(free.x[np.clip(i, 0, 1499)] - r.x[::50]).max() < 1.0


def test_weights_vector_and_batch_rollout(dmp):
    w = dmp.weights
    assert w.shape == (dmp.n_weights,) == (100,)
    rng = np.random.default_rng(0)
    W = w + rng.standard_normal((3, w.size))
    Yb = dmp.rollout(T=300, weights=W)
    assert Yb.shape == (3, 300, 2)
    m2 = DMP(n_basis=50).fit(SNAKE[:1])
    for b in range(3):
        m2.weights = W[b]
        np.testing.assert_allclose(m2.rollout(T=300), Yb[b], atol=1e-10)
        np.testing.assert_array_equal(m2.weights, W[b])
    # forcing weights act per dimension: dimension-major layout
    m2.weights = w
    w_x = w.copy()
    w_x[:50] += 1.0
    m2.weights = w_x
    d = m2.rollout(T=300) - dmp.rollout(T=300)
    assert np.abs(d[:, 0]).max() > 1e-3 and np.abs(d[:, 1]).max() < 1e-12


def test_several_demos():
    one = DMP(n_basis=50).fit(SNAKE[:1])
    twice = DMP(n_basis=50).fit([SNAKE[0], SNAKE[0]])
    # the same data twice is the same least-squares problem: the same forcing term (the
    # weights of 50 overlapping RBFs are ill-conditioned, so compare what they produce)
    np.testing.assert_allclose(twice.rollout(), one.rollout(), atol=1e-6)
    many = DMP(n_basis=50).fit(SNAKE[:4])
    errs = [_rmse(many.rollout(T=1000, start=d.x[0], goal=d.x[-1]), d.x) for d in SNAKE[:4]]
    assert max(errs) < 4.0  # mm: one shared forcing term for four demos


def test_reference(dmp):
    ref = dmp.reference(T=200)
    assert ref.mu.shape == (200, 2) and ref.Q.shape == (200, 2, 2)
    ref2 = dmp.reference(T=200, order=2)
    assert ref2.mu.shape == (200, 4)
    np.testing.assert_allclose(ref2.mu[:, :2], ref.mu)
    assert ref.dt == pytest.approx(dmp.tau_ / 199)


def test_goal_equal_to_start():
    t = np.linspace(0, 1, 200)
    loop = np.column_stack([np.sin(2 * np.pi * t), 1 - np.cos(2 * np.pi * t) + t])  # x returns to its start
    with pytest.raises(InputError, match="goal equals start in dimension 0"):
        DMP(n_basis=20).fit([(t, loop)])
    m = DMP(n_basis=30, scaling="none", regression="global").fit([(t, loop)])
    assert _rmse(m.rollout(T=200), loop) < 0.01
    m2 = DMP(n_basis=20).fit(SNAKE[:1])
    with pytest.raises(InputError, match="goal equals start"):
        m2.rollout(goal=m2.start_)


def test_bad_input_and_no_mutation():
    t = SNAKE[0].t.copy()
    x = SNAKE[0].x.copy()
    t.setflags(write=False)
    DMP(n_basis=10).fit([(t, x)])
    np.testing.assert_array_equal(t, SNAKE[0].t)
    np.testing.assert_array_equal(x, SNAKE[0].x)
    xn = x.copy()
    xn[10, 1] = np.nan
    with pytest.raises(InputError, match="sample 10"):
        DMP().fit([(t, xn)])
    with pytest.raises(InputError):
        DMP(n_basis=10).fit(SNAKE[:1]).rollout(T=1)
    with pytest.raises(InputError):
        DMP(n_basis=10).fit(SNAKE[:1]).rollout(goal=[1.0, np.nan])
    g = np.array([1.0, 2.0])
    DMP(n_basis=10).fit(SNAKE[:1]).rollout(goal=g)
    np.testing.assert_array_equal(g, [1.0, 2.0])


def test_save_load(tmp_path, dmp):
    dmp.save(tmp_path / "dmp.npz")
    m = DMP.load(tmp_path / "dmp.npz")
    np.testing.assert_allclose(m.rollout(T=300), dmp.rollout(T=300))


# ---------------------------------------------------------------------- GMR forcing (Fig. 3)
@pytest.fixture(scope="module")
def gmr_dmp():
    return DMP(forcing="gmr", n_components=10).fit(SNAKE[:4])


def test_gmr_forcing_reproduces_demo():
    m = DMP(forcing="gmr", n_components=10).fit(SNAKE[:1])
    assert _rmse(m.rollout(T=1000), SNAKE[0].x) < 0.75
    # the forcing is GMR on the joint [s, f] (eq. 18)
    s = np.linspace(0.05, 1.0, 30)
    mean, _ = m.gmm_.regress(s[:, None], in_dims=[0], out_dims=[1, 2])
    np.testing.assert_allclose(m.forcing_term(s), mean, atol=1e-10)


def test_gmr_forcing_converges_and_scales(gmr_dmp):
    g = np.array([-5.0, 8.0])
    y = gmr_dmp.rollout(T=3000, goal=g, duration=4.0 * gmr_dmp.tau_)
    np.testing.assert_allclose(y[-1], g, atol=1e-3)


def test_gmr_reference_covariance_matches_monte_carlo(gmr_dmp):
    from occtrl.models.spring_damper import rollout as sd_rollout

    T = 300
    ref = gmr_dmp.reference(T=T)
    assert ref.cov.shape == (T, 2, 2)
    np.testing.assert_allclose(ref.cov[0], 0.0, atol=1e-12)  # the start is given
    r = gmr_dmp.rollout(T=T, full=True)
    mu_f, cov_f = gmr_dmp._gmr_forcing(r.s)
    L = np.linalg.cholesky(cov_f + 1e-12 * np.eye(2))
    a = gmr_dmp.goal_ - gmr_dmp.start_
    eps = np.random.default_rng(0).standard_normal((2, 4000))
    f = mu_f[:, :, None] + np.einsum("tij,jn->tin", L, eps)  # (T, 2, n): one eps per movement
    u = (gmr_dmp.stiffness * gmr_dmp.goal_[None, :, None] + a[None, :, None] * f).reshape(T, -1)
    h = (r.t[1] - r.t[0]) / gmr_dmp.tau_
    x, _ = sd_rollout(gmr_dmp.stiffness, gmr_dmp.damping, h, u, np.repeat(gmr_dmp.start_, 4000), np.repeat(r.dx[0] * gmr_dmp.tau_, 4000))
    x = x.reshape(T, 2, 4000)
    mc = np.einsum("tin,tjn->tij", x - x.mean(2, keepdims=True), x - x.mean(2, keepdims=True)) / 3999
    scale = np.abs(ref.cov).max()
    assert np.abs(mc - ref.cov).max() < 0.1 * scale
    np.testing.assert_allclose(x.mean(2), r.x, atol=0.2)


def test_gmr_save_load_and_no_weights(tmp_path, gmr_dmp):
    gmr_dmp.save(tmp_path / "g.npz")
    m = DMP.load(tmp_path / "g.npz")
    np.testing.assert_allclose(m.rollout(T=200), gmr_dmp.rollout(T=200), atol=1e-10)
    with pytest.raises(InputError, match="no basis weights"):
        _ = gmr_dmp.weights


@pytest.mark.parametrize("bad", ["abc", ["abc"], [[[1.0, 2.0], [3.0]]], [np.array([["a"]] * 5)]])
def test_strings_and_ragged_demos_rejected_clearly(bad):
    with pytest.raises(InputError, match="string|numeric array|expected demonstrations"):
        DMP(5).fit(bad)


def test_reference_time_step_and_sizes(dmp):
    ref = dmp.reference(200)
    np.testing.assert_allclose(ref.dt, dmp.tau_ / 199)
    # a longer horizon at the same step: the first 200 steps are the same movement
    long = dmp.reference(400, dt=ref.dt)
    np.testing.assert_allclose(long.mu[:200], ref.mu, rtol=1e-9, atol=1e-9)
    for T in (1, 2.5, None):
        if T is None:
            continue
        with pytest.raises(InputError, match="T must be an integer >= 2"):
            dmp.reference(T)
    with pytest.raises(InputError, match="dt must be finite and > 0"):
        dmp.reference(10, dt=-1.0)
    with pytest.raises(InputError, match="n_basis must be an integer >= 2"):
        DMP(n_basis=7.5)


def test_real_settings_are_named_errors():
    # issue 15 (catalogue): stiffness=None/"abc" gave a ufunc TypeError, 1e300 an SVD failure,
    # rollout tau="abc" a raw float() error
    for kw in (dict(stiffness=None), dict(stiffness="abc"), dict(stiffness=1e300), dict(damping="abc"), dict(alpha="abc")):
        with pytest.raises(InputError, match=next(iter(kw))):
            DMP(10, **kw)
    t = np.linspace(0, 1, 40)
    dmp = DMP(10).fit([(t, np.column_stack([t, 1 - t**2]))])
    for tau in ("abc", np.array([1.0, 2.0]), 1 + 1j, -1.0):
        with pytest.raises(InputError, match="tau"):
            dmp.rollout(50, tau=tau)
    with pytest.raises(InputError, match="t: value"):
        DMP(10).fit([(t * 1e160, np.column_stack([t, 1 - t**2]))])
