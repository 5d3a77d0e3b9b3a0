import numpy as np
import pytest

from occtrl.ds.policy import Policy
from occtrl.exceptions import InputError, NotFittedError


class Linear(Policy):
    """xdot = -a (x - x*) with V = |x - x*|^2 (closed-form flows)."""

    has_energy = True

    def __init__(self, a=1.0, target=(0.0, 0.0)):
        self.a = a
        self.attractor = np.asarray(target, float)
        self._mark_fitted()

    def _config(self):
        return {"a": self.a}

    def _velocity(self, x):
        return -self.a * (x - self.attractor)

    def _energy(self, x):
        return ((x - self.attractor) ** 2).sum(1)


def test_euler_rollout_matches_closed_form_and_stops_per_start():
    p = Linear(a=2.0, target=(1.0, -1.0))
    x0 = np.array([[11.0, -1.0], [1.0, 4.0], [1.5, -1.0]])
    dt, tol = 0.01, 1e-2
    run = p.rollout(x0, dt, 5000, tol=tol)
    # Euler: x_s - x* = (1 - a dt)^s (x0 - x*); first s with |.| < tol
    d0 = np.linalg.norm(x0 - p.attractor, axis=1)
    expected = np.ceil(np.log(tol / d0) / np.log(1 - 2.0 * dt)).astype(int)
    assert np.array_equal(run.steps, expected)
    assert run.converged.all()
    assert run.x.shape == (expected.max() + 1, 3, 2)
    s = expected[2]
    np.testing.assert_allclose(run.x[s, 2], p.attractor + (1 - 2.0 * dt) ** s * (x0[2] - p.attractor), rtol=1e-12)
    np.testing.assert_allclose(run.x[-1, 2], run.x[s, 2])  # frozen after convergence
    np.testing.assert_allclose(run.path(1)[-1], run.x[expected[1], 1])


def test_rk4_rollout_matches_exponential():
    p = Linear(a=1.0)
    run = p.rollout(np.array([3.0, 4.0]), 0.05, 40, tol=0.0, method="rk4")
    np.testing.assert_allclose(run.x[-1, 0], np.array([3.0, 4.0]) * np.exp(-2.0), rtol=1e-6)
    assert not run.converged[0] and run.final_distance[0] == pytest.approx(5 * np.exp(-2.0), rel=1e-6)


def test_energy_substeps_fix_a_stiff_step():
    # a dt = 2.5: plain Euler multiplies by -1.5 each step and diverges
    p = Linear(a=25.0)
    x0 = np.array([[1.0, 0.0]])
    plain = p.rollout(x0, 0.1, 20, tol=1e-6, max_substeps=1)
    sub = p.rollout(x0, 0.1, 20, tol=1e-6, max_substeps=16)
    assert plain.final_distance[0] > 1e3
    assert sub.converged[0]
    e = (sub.x[:, 0] ** 2).sum(1)
    assert (np.diff(e) <= 0).all()


def test_bad_input_and_caller_arrays_untouched():
    p = Linear()
    x = np.array([[1.0, 2.0]])
    before = x.copy()
    p.rollout(x, 0.1, 3)
    p.f(x)
    np.testing.assert_array_equal(x, before)
    with pytest.raises(InputError, match=r"expected \(N, 2\)"):
        p.f(np.zeros((3, 3)))
    with pytest.raises(InputError, match="non-finite.*sample 1"):
        p.f(np.array([[0.0, 0.0], [np.nan, 1.0]]))
    with pytest.raises(InputError, match="dt"):
        p.rollout(x, 0.0, 3)
    with pytest.raises(InputError, match="method"):
        p.rollout(x, 0.1, 3, method="heun")
    assert p.f(np.array([1.0, 1.0])).shape == (2,)


def test_unfitted_policy_raises():
    class Empty(Policy):
        def _config(self):
            return {}

        def _velocity(self, x):
            return x

    with pytest.raises(NotFittedError):
        Empty().f(np.zeros(2))


class Orbit(Policy):
    """A stable focus with a limit cycle: xdot = (1 - r^2 / R^2) x + w J x around the origin.
    States inside r = R spiral out to the circle of radius R and circle on it at speed w R."""

    def __init__(self, R=0.5, w=4.0):
        self.R, self.w = R, w
        self.attractor = np.zeros(2)
        self._mark_fitted()

    def _config(self):
        return {"R": self.R, "w": self.w}

    def _velocity(self, x):
        r2 = (x**2).sum(1, keepdims=True)
        return (1 - r2 / self.R**2) * x + self.w * np.column_stack([-x[:, 1], x[:, 0]])


def test_settled_means_inside_the_ball_and_slow_at_the_end():
    # issue 15 item 18d: entering the ball is not convergence. On the limit cycle r = 0.5 the
    # state stays inside the 1 mm ball forever but moves at w R = 2 mm/s
    p = Orbit()
    x0 = np.array([[0.3, 0.0], [2.0, 0.0]])
    frozen = p.rollout(x0, 0.001, 20000, tol=1.0)
    assert frozen.converged[0]  # "entered the ball": the old, frozen definition
    run = p.rollout(x0, 0.001, 20000, tol=1.0, stop=False, speed_tol=1.0)
    assert run.x.shape[0] == 20001  # no freezing, no early stop
    # Euler's invariant circle: |1 + dt g + i w dt| = 1 with g = 1 - r^2 / R^2
    dt, R, w = 0.001, 0.5, 4.0
    g = (np.sqrt(1 - (w * dt) ** 2) - 1) / dt
    r_cycle = R * np.sqrt(1 - g)
    np.testing.assert_allclose(run.final_distance, r_cycle, rtol=1e-9)
    np.testing.assert_allclose(run.final_speed, r_cycle * np.hypot(g, w), rtol=1e-9)  # about w R = 2 mm/s
    assert not run.converged.any()
    assert p.rollout(x0, 0.001, 20000, tol=1.0, stop=False, speed_tol=3.0).converged.all()
    # a truly stable system settles, and its final speed is the closed form a |x_T - x*|
    lin = Linear(a=2.0)
    r = lin.rollout(np.array([[3.0, 4.0]]), 0.01, 3000, tol=1.0, stop=False, speed_tol=1.0)
    assert r.converged[0] and r.final_speed[0] == pytest.approx(2.0 * r.final_distance[0], rel=1e-12)
    with pytest.raises(InputError, match="speed_tol"):
        lin.rollout(np.zeros((1, 2)), 0.01, 10, speed_tol=0.0)


@pytest.mark.parametrize("scale", [1e12, 1e160, 1e-12, 1e-150])
@pytest.mark.parametrize("name", ["SEDS", "GMRDS", "DiffeomorphicDS", "CLFDM"])
def test_methods_are_scale_equivariant_from_1e_150_to_1e160(name, scale):
    # issue 15 item 13: data at 1e12 gave obscure errors, at 1e160 NaN. The methods are
    # equivariant to a change of length unit (with reg = 0, the one absolute parameter):
    # fitted on c x they give c f(x), to round-off, and stay finite
    import occtrl as oc
    from occtrl import ds
    from occtrl.data import Demo

    kw = {"SEDS": dict(n_components=3, subsample=25, max_iter=40, jit=False, reg=0.0), "GMRDS": dict(n_components=3, reg=0.0),
          "DiffeomorphicDS": dict(n_iter=20), "CLFDM": dict(n_components=3, max_iter=30, reg=0.0)}[name]
    base = oc.data.lasa("Angle")[:4]
    demos = lambda c: [Demo(d.t, d.x * c) for d in base]  # noqa: E731  (finite-difference velocities, scaled alike)
    ref = getattr(ds, name)(**kw).fit(demos(1.0))
    m = getattr(ds, name)(**kw).fit(demos(scale))
    if name == "CLFDM":
        # V is learned by IPOPT on a non-convex objective: the round-off of the scaled data
        # sends it to another iterate. V lives in normalized units, so the same V serves both
        assert np.isfinite(m.lyapunov_.P).all()
        m.lyapunov_ = ref.lyapunov_
    x = base[0].x[::25]
    if name == "SEDS":
        # the warm start (EM + the convex stable regression) is equivariant to round-off; 40
        # L-BFGS iterations of IPOPT on the non-convex objective from it amplify that
        # round-off to ~1e-6 relative. The mixture lives in normalized units: the same one
        # then serves both, so the rest (units in and out, f, V, rollouts) is checked to round-off
        assert m.objective_init_ == pytest.approx(ref.objective_init_, rel=1e-10)
        np.testing.assert_allclose(m.f(x * scale) / scale, ref.f(x), rtol=1e-4, atol=1e-4 * np.abs(ref.f(x)).max())
        m.mixture_, m.cond_cov_ = ref.mixture_, ref.cond_cov_
    f = m.f(x * scale)
    assert np.isfinite(f).all()
    np.testing.assert_allclose(f / scale, ref.f(x), rtol=1e-9, atol=1e-9 * np.abs(ref.f(x)).max())
    if m.has_energy:
        np.testing.assert_allclose(m.energy(x * scale), ref.energy(x), rtol=1e-9)
    run = m.rollout(x[:2] * scale, 0.01, 50, tol=1e-3 * scale, stop=False, speed_tol=np.inf)
    np.testing.assert_allclose(run.final_distance / scale, ref.rollout(x[:2], 0.01, 50, tol=1e-3, stop=False).final_distance, rtol=1e-8)


def test_settle_is_the_rollout_verdict_without_the_trajectories():
    import occtrl as oc
    from occtrl.ds import DiffeomorphicDS

    p = Orbit()
    x0 = np.array([[0.3, 0.0], [2.0, 0.0]])
    run = p.rollout(x0, 0.001, 5000, tol=1.0, stop=False, max_substeps=1, speed_tol=3.0)
    ok, dist, speed = p.settle(x0, 0.001, 5000, tol=1.0, speed_tol=3.0)
    np.testing.assert_array_equal(ok, run.converged)
    np.testing.assert_allclose(dist, run.final_distance, rtol=1e-12)
    np.testing.assert_allclose(speed, run.final_speed, rtol=1e-12)
    # the diffeomorphic DS integrates in z and maps back once: the same final states
    d = oc.data.lasa("Angle")
    m = DiffeomorphicDS(n_iter=20).fit(d[:4])
    x0 = np.array([x.x[0] for x in d[4:]])
    run = m.rollout(x0, 0.01, 400, tol=1.0, stop=False, speed_tol=1.0)
    ok, dist, speed = m.settle(x0, 0.01, 400)
    np.testing.assert_array_equal(ok, run.converged)
    np.testing.assert_allclose(dist, run.final_distance, rtol=1e-9, atol=1e-12)


def test_rollout_settings_and_divergence_are_reported():
    # issue 15 (catalogue): dt=None a raw TypeError, dt=inf / 1e300 or a start at 1e160
    # returned non-finite states silently, an empty start a reshape error
    from occtrl.exceptions import SolverError

    lin = Linear(a=2.0)
    x0 = np.array([[3.0, 4.0]])
    for dt in (None, "abc", np.inf, 0.0, 1 + 1j):
        with pytest.raises(InputError, match="dt"):
            lin.rollout(x0, dt, 10)
    for T in (None, 2.5, 10**9):
        with pytest.raises(InputError, match="T"):
            lin.rollout(x0, 0.01, T)
    with pytest.raises(InputError, match="x0"):
        lin.rollout(np.empty((0, 2)), 0.01, 10)
    with pytest.raises(SolverError, match="float64 range"):
        lin.rollout(x0, 1e300, 10)
    assert np.isfinite(lin.rollout(x0 * 1e150, 0.01, 10).x).all()  # far but representable: fine


def test_field_overflow_far_from_the_data_is_reported():
    # issue 15 (catalogue): f at 1e160 returned inf velocities silently
    from occtrl.exceptions import SolverError

    lin = Linear(a=2.0)
    np.testing.assert_allclose(lin.f(np.array([3.0, 4.0])), -2.0 * np.array([3.0, 4.0]))
    with pytest.raises(SolverError, match="float64 range"):
        lin.f(np.array([[1e308, 0.0]]))
