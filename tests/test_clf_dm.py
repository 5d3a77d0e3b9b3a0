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


@pytest.fixture(scope="module")
def sharpc():
    from occtrl.ds.benchmark import make_policy

    d = oc.data.lasa("Sharpc")
    return d, make_policy("clf_dm").fit(d[:4])


def _benchmark_rollout(d, m):
    """Plain Euler rollouts without freezing from the LASA benchmark's 55 starts (48 perturbed,
    7 demo starts), with the demos' step, for 30 demo lengths."""
    from occtrl.ds.metrics import perturbed_starts

    starts = np.array([x.x[0] for x in d])
    allx = np.vstack([x.x for x in d])
    diag = float(np.linalg.norm(allx.max(0) - allx.min(0)))
    x0 = np.vstack([perturbed_starts(starts, 12, 0.01, 0.02, diag, 0), perturbed_starts(starts, 36, 0.05, 0.0625, diag, 1), starts])
    dt = float(np.mean([x.duration / (x.T - 1) for x in d]))
    return m.rollout(x0, dt, 30 * 1000, tol=1.0, stop=False, max_substeps=1, speed_tol=1.0)


def test_sharpc_settles_with_plain_euler_without_freezing(sharpc):
    # issue 15 item 18d: before, a plain Euler rollout without freezing ended 3.4-3.6 mm from
    # the target, still moving at 4.6 mm/s, from every one of the benchmark's 55 starts
    run = _benchmark_rollout(*sharpc)
    assert run.converged.all()
    assert run.final_distance.max() < 1e-6 and run.final_speed.max() < 1e-5


def test_khamesh_settles_with_plain_euler_without_freezing():
    # issue 15 item 18d: with unbounded centers, V grew a one-sided wall (|P^l mu^l| = 80) that
    # 7 of the 48 perturbed starts' Euler rollouts cycled across, 5.6 mm from the target
    from occtrl.ds.benchmark import make_policy

    d = oc.data.lasa("Khamesh")
    m = make_policy("clf_dm").fit(d[:4])
    run = _benchmark_rollout(d, m)
    assert run.converged.all()
    assert run.final_distance.max() < 1e-6 and run.final_speed.max() < 1e-5


def test_target_is_an_equilibrium_of_the_corrected_field_near_it(sharpc):
    _, m = sharpc
    assert m.scale_ * np.linalg.norm(m.mixture_(np.zeros((1, 2)))) > 1.0  # the GMR alone does not vanish there (mm/s)
    np.testing.assert_allclose(m.f(m.attractor), 0.0)
    a = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    dirs = np.column_stack([np.cos(a), np.sin(a)])
    # the field is O(|x - x*|): within sigma it is the linear system -k (x - x*) (+ a descent correction)
    for r in (1e-2, 1e-4, 1e-6):
        x = m.attractor + r * dirs
        f = m.f(x)
        ratio = np.linalg.norm(f, axis=1) / r
        assert ratio.max() < 3 * m.settle_gain_ and ratio.min() > 0.5 * m.settle_gain_
        assert (np.einsum("nd,nd->n", f, x - m.attractor) < 0).all()  # pointing inwards
    # without the blend (the original method) the corrected field tends to a non-zero limit
    from occtrl.ds import CLFDM

    raw = CLFDM(**{**m._config(), "settle_radius": 0.0})
    raw.__dict__.update({k: v for k, v in m.__dict__.items() if k.endswith("_") or k == "attractor"})
    raw.settle_sigma_, raw.settle_gain_ = 0.0, 0.0
    raw._mark_fitted()
    assert np.linalg.norm(raw.f(m.attractor + 1e-6 * dirs), axis=1).min() > 1.0  # mm/s at 1 nm from the target


def test_settings_are_checked_without_int():
    # issue 15 (catalogue): n_asym=-1 / 10**9 reached casadi (assertion / bad_alloc),
    # n_components=None int()
    from occtrl.exceptions import InputError

    for kw in (dict(n_components=None), dict(n_asym=-1), dict(n_asym=10**9), dict(subsample=0), dict(max_iter="abc"),
               dict(rho_margin="abc"), dict(w=np.nan)):
        with pytest.raises(InputError, match=next(iter(kw))):
            CLFDM(**kw)
