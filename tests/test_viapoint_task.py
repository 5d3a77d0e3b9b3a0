import numpy as np

from occtrl.refine import ViapointTask


def test_shapes_and_zero_weights_baseline():
    t = ViapointTask(1)
    assert t.T == 76 and t.i_via == 30 and t.n_params == 10
    y, ydd = t.rollout(np.zeros(10))
    assert y.shape == (1, 76, 1)
    # no forcing: the delayed-goal spring-damper converges to the attractor 4.0
    assert abs(y[0, -1, 0] - 4.0) < 1e-3
    np.testing.assert_allclose(t.step_costs(np.zeros((3, 10))).sum(1), t.cost(np.zeros((3, 10))))


def test_rollout_is_affine_and_matches_finite_difference_acceleration():
    t = ViapointTask(2)
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(2, 20)) * 50
    ya, _ = t.rollout(a)
    yb, _ = t.rollout(b)
    ym, _ = t.rollout(0.5 * (a + b))
    np.testing.assert_allclose(ym, 0.5 * (ya + yb), atol=1e-10)
    y, ydd = t.rollout(a)
    # Euler: y[t+1] - 2 y[t] + y[t-1] = dt^2 ydd[t-1]
    np.testing.assert_allclose(np.diff(y[0], 2, axis=0), t.dt**2 * ydd[0, :-2], atol=1e-9)


def test_exact_optimum_is_a_minimum():
    t = ViapointTask(1)
    theta, J = t.optimum()
    assert 0.02 < J < 0.0267 + 1e-4  # dmpbbo reports 0.0267 for this task
    rng = np.random.default_rng(1)
    around = theta + rng.normal(size=(200, 10)) * 1.0
    assert t.cost(around).min() >= J - 1e-9
