import numpy as np
import pytest
from scipy.optimize import minimize

import occtrl as oc
from occtrl.ds import CLFDM

FAST = dict(n_components=4, subsample=20, max_iter=80, lyapunov_subsample=2)


@pytest.fixture(scope="module", params=["CShape", "Snake"])
def fitted(request):
    d = oc.data.lasa(request.param)
    return d, CLFDM(**FAST).fit(d[:4])


def _grid(d, m, n=40, pad=10.0):
    allx = np.vstack([x.x for x in d])
    g = np.stack(np.meshgrid(*[np.linspace(a - pad, b + pad, n) for a, b in zip(allx.min(0), allx.max(0))]), -1).reshape(-1, 2)
    return g[np.linalg.norm(g - m.attractor, axis=1) > 1e-3]


def test_dv_dt_negative_on_a_grid(fitted):
    d, m = fitted
    g = _grid(d, m)
    f = m.f(g)
    h = 1e-7
    vdot_fd = (m.energy(g + h * f) - m.energy(g - h * f)) / (2 * h)  # finite differences along the flow
    assert (vdot_fd < 0).all()
    # and the required rate: Vdot <= -rho |grad V|
    _, gv = m.lyapunov_.value_and_gradient((g - m.attractor) / m.scale_)
    gv /= m.scale_
    assert (np.einsum("nd,nd->n", gv, f) <= -m.rho(g) * np.linalg.norm(gv, axis=1) * (1 - 1e-9)).all()
    assert (m.energy(g) > 0).all()


def test_correction_is_the_minimal_norm_qp_solution(fitted):
    d, m = fitted
    g = _grid(d, m, n=5)
    fh = m.unstable_velocity(g)
    f = m.f(g)
    _, gv = m.lyapunov_.value_and_gradient((g - m.attractor) / m.scale_)
    gv /= m.scale_
    rho = m.rho(g) * np.linalg.norm(gv, axis=1)
    for i in range(len(g)):
        cons = {"type": "ineq", "fun": lambda u, i=i: -(gv[i] @ (fh[i] + u) + rho[i])}
        res = minimize(lambda u: u @ u, np.zeros(2), jac=lambda u: 2 * u, constraints=[cons], method="SLSQP", tol=1e-12)
        np.testing.assert_allclose(fh[i] + res.x, f[i], atol=1e-5 * (1 + np.abs(f[i]).max()))


def test_rollouts_from_random_starts_in_a_box_converge(fitted):
    d, m = fitted
    allx = np.vstack([x.x for x in d])
    lo, hi = allx.min(0), allx.max(0)
    x0 = np.random.default_rng(0).uniform(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo), size=(20, 2))
    run = m.rollout(x0, 0.01, 20000, tol=1.0)
    assert run.converged.all()
    np.testing.assert_allclose(m.f(m.attractor), 0.0)
