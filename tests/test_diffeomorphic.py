import numpy as np
import pytest

import occtrl as oc
from occtrl.ds import DiffeomorphicDS
from occtrl.exceptions import InputError


@pytest.fixture(scope="module", params=["GShape", "Snake"])
def fitted(request):
    d = oc.data.lasa(request.param)
    return d, DiffeomorphicDS(n_iter=80).fit(d[:4])


def _box(d, n=60, pad=0.1):
    allx = np.vstack([x.x for x in d])
    lo, hi = allx.min(0), allx.max(0)
    w = hi - lo
    return np.stack(np.meshgrid(*[np.linspace(a - pad * c, b + pad * c, n) for a, b, c in zip(lo, hi, w)]), -1).reshape(-1, 2)


def test_invertible_on_the_bounding_box(fitted):
    d, m = fitted
    g = _box(d) - m.attractor
    assert (m.jacobian_determinant(g) > 0).all()
    # each translation satisfies the sufficient condition rho |v| < sqrt(e/2)
    assert (m.rhos_ * np.linalg.norm(m.vectors_, axis=1) < np.sqrt(np.e / 2)).all()
    np.testing.assert_allclose(m.forward(m.inverse(g)), g, atol=1e-9)
    np.testing.assert_allclose(m.inverse(m.forward(g)), g, atol=1e-9)


def test_jacobian_matches_finite_differences(fitted):
    _, m = fitted
    z = np.random.default_rng(0).normal(size=(50, 2)) * 15
    _, J = m.forward(z, jacobian=True)
    h = 1e-6
    fd = np.stack([(m.forward(z + h * e) - m.forward(z - h * e)) / (2 * h) for e in np.eye(2)], axis=2)
    np.testing.assert_allclose(J, fd, rtol=1e-6, atol=1e-6)


def test_line_is_mapped_onto_the_mean_demo_and_target_is_fixed(fitted):
    d, m = fitted
    Y = m.reference_ - m.attractor
    seg = np.linalg.norm(np.diff(Y, axis=0), axis=1)
    s = np.r_[0, np.cumsum(seg)] / seg.sum()
    X = Y[0] * (1 - s)[:, None]
    scale = np.linalg.norm(np.ptp(Y, axis=0))
    assert np.abs(m.forward(X) - Y).max() < 0.15 * scale
    np.testing.assert_allclose(m.forward(np.zeros((1, 2))), 0.0, atol=1e-9)
    np.testing.assert_allclose(m.f(m.attractor), 0.0, atol=1e-9)


def test_energy_decreases_along_the_flow_and_rollouts_converge(fitted):
    d, m = fitted
    g = _box(d, 30)
    g = g[np.linalg.norm(g - m.attractor, axis=1) > 1e-3]
    f = m.f(g)
    h = 1e-6
    assert ((m.energy(g + h * f) - m.energy(g - h * f)) / (2 * h) < 0).all()
    x0 = np.random.default_rng(2).uniform(g.min(0), g.max(0), size=(20, 2))
    run = m.rollout(x0, 0.05, 4000, tol=1.0)
    assert run.converged.all()


def test_z_space_rollout_agrees_with_integrating_f(fitted):
    d, m = fitted
    x0 = np.array([d[4].x[0]])
    fast = m.rollout(x0, 0.02, 12, tol=0.0, method="rk4")
    from occtrl.ds.policy import Policy

    m._max_substeps = 1  # plain RK4 on f(x) = J(z) zdot(z), z = Phi^-1(x) at every stage
    slow = Policy._integrate(m, m._states(x0)[0], 0.02, 12, 0.0, False, "rk4")
    np.testing.assert_allclose(fast.x[:, 0], slow.x[:, 0], atol=1e-5)


def test_return_gain_pulls_perturbed_states_back_to_the_demo():
    d = oc.data.lasa("Angle")
    free = DiffeomorphicDS(n_iter=60).fit(d[:4])
    pulled = DiffeomorphicDS(n_iter=60, return_gain=3.0).fit(d[:4])
    x0 = free.reference_[0] + np.array([6.0, -6.0])
    ref = free.reference_

    def mean_gap(m):
        r = m.rollout(x0, 0.005, 600, tol=0.0)
        return np.mean([np.min(np.linalg.norm(ref - p, axis=1)) for p in r.x[:, 0]])

    assert mean_gap(pulled) < 0.7 * mean_gap(free)


def test_bad_options():
    with pytest.raises(InputError, match="beta"):
        DiffeomorphicDS(beta=0.0)
    with pytest.raises(InputError, match="return_gain"):
        DiffeomorphicDS(return_gain=-1.0)


def test_settings_are_checked_without_int():
    # issue 15 (catalogue): n_iter=None/10**30 reached int() or looped, beta=1e-300 returned
    # a non-finite model, beta="abc" a raw TypeError
    for kw in (dict(n_iter=None), dict(n_iter=10**30), dict(beta=1e-300), dict(beta="abc"), dict(beta=2.0),
               dict(n_points=1), dict(safety="abc"), dict(return_gain=-1.0)):
        with pytest.raises(InputError, match=next(iter(kw))):
            DiffeomorphicDS(**kw)
