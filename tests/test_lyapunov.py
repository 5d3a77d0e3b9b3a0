import numpy as np
import pytest

import occtrl as oc
from occtrl.ds import WSAQF, training_data
from occtrl.exceptions import InputError


@pytest.fixture(scope="module")
def learned():
    data = training_data(oc.data.lasa("CShape")[:4], subsample=20)
    s = np.sqrt(np.mean(data.x**2))
    return data, s, WSAQF.fit(data.x / s, data.xdot / s, n_asym=2, max_iter=80)


def test_constraints_hold_at_the_optimum(learned):
    data, s, V = learned
    assert np.trace(V.P[0]) == pytest.approx(1.0, abs=1e-6)
    for P in V.P:
        assert np.linalg.eigvalsh(P).min() > 0
        assert np.allclose(P, P.T)
    assert all(np.trace(P) <= 5.0 + 1e-6 for P in V.P[1:])
    assert np.abs(V.mu).max() <= 1.0 * np.linalg.norm(data.x / s, axis=1).max() * (1 + 1e-9)  # mu_max = 1
    assert V.objective_ < V.objective_init_


def test_gradient_matches_finite_differences_and_points_outward(learned):
    _, _, V = learned
    x = np.random.default_rng(0).normal(size=(300, 2)) * 1.5
    _, g = V.value_and_gradient(x)
    h = 1e-6
    fd = np.column_stack([(V.value_and_gradient(x + h * e)[0] - V.value_and_gradient(x - h * e)[0]) / (2 * h) for e in np.eye(2)])
    np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-7)
    assert (np.einsum("nd,nd->n", x, g) > 0).all()  # no critical point but the target


def test_positive_definite_with_minimum_at_target(learned):
    _, _, V = learned
    x = np.random.default_rng(1).normal(size=(500, 2)) * 3
    v, _ = V.value_and_gradient(x)
    assert (v > 0).all()
    assert V.value_and_gradient(np.zeros((1, 2)))[0][0] == 0.0


def test_learned_function_decreases_along_more_demo_samples_than_a_quadratic(learned):
    data, s, V = learned
    x, xd = data.x / s, data.xdot
    _, g = V.value_and_gradient(x)
    frac_wsaqf = np.mean(np.einsum("nd,nd->n", g, xd) < 0)
    frac_quad = np.mean(np.einsum("nd,nd->n", x, xd) < 0)
    assert frac_wsaqf > frac_quad


def test_center_bound_limits_the_terms_walls_at_the_target():
    # unbounded, the centers of Khamesh's V went to 90 times the data's extent (issue 15, 18d)
    data = training_data(oc.data.lasa("Khamesh")[:4], subsample=20)
    s = np.sqrt(np.mean(data.x**2))
    r = np.linalg.norm(data.x / s, axis=1).max()
    for mu_max in (0.5, 2.0):
        V = WSAQF.fit(data.x / s, data.xdot / s, n_asym=3, max_iter=80, trace_max=1.0, mu_max=mu_max)
        assert np.abs(V.mu).max() <= mu_max * r * (1 + 1e-9)
        steep = max(np.linalg.norm(P @ m) for P, m in zip(V.P[1:], V.mu))
        assert steep <= np.sqrt(2) * mu_max * r * (1 + 1e-9)  # |P mu| <= |P|_2 |mu|_2, |P|_2 <= trace = 1
    with pytest.raises(InputError, match="mu_max"):
        WSAQF.fit(data.x / s, data.xdot / s, mu_max=0.0)


def test_no_moving_samples_is_an_error():
    with pytest.raises(InputError, match="nonzero velocity"):
        WSAQF.fit(np.ones((5, 2)), np.zeros((5, 2)))
