import numpy as np
import pytest
from scipy.stats import multivariate_normal

import occtrl as oc
from occtrl.ds import SEDS, training_data
from occtrl.exceptions import InputError

FAST = dict(n_components=3, subsample=25, max_iter=60, jit=False)


@pytest.fixture(scope="module", params=["Angle", "Sine"])
def fitted(request):
    d = oc.data.lasa(request.param)
    return d, SEDS(**FAST).fit(d[:4])


def test_stability_constraints_hold_at_the_optimum(fitted):
    d, m = fitted
    for A in m.A:
        assert np.linalg.eigvalsh(A + A.T).max() <= -2 * m.eps * (1 - 1e-9)
    np.testing.assert_allclose(m.mixture_.b, 0.0, atol=0)  # b_k = -A_k x* with x* = 0 in normalized units
    np.testing.assert_allclose(m.f(m.attractor), 0.0, atol=1e-12)
    # f(x) = sum_k h_k(x) A_k (x - x*) with h_k from the data-unit GMM (eq. 45)
    pri, mu, cov = m.joint_gmm()
    x = np.vstack([t.x[::97] for t in d[:4]])
    logp = np.array([np.log(p) + multivariate_normal(mu[k, :2], cov[k, :2, :2]).logpdf(x) for k, p in enumerate(pri)]).T
    h = np.exp(logp - logp.max(1, keepdims=True))
    h /= h.sum(1, keepdims=True)
    np.testing.assert_allclose(m.f(x), np.einsum("nk,kij,nj->ni", h, m.A, x - m.attractor), rtol=1e-9, atol=1e-9)
    # V = |x - x*|^2 decreases along f on a grid around the data
    allx = np.vstack([x.x for x in d])
    g = np.stack(np.meshgrid(*[np.linspace(a - 20, b + 20, 40) for a, b in zip(allx.min(0), allx.max(0))]), -1).reshape(-1, 2)
    g = g[np.linalg.norm(g - m.attractor, axis=1) > 1e-6]
    vdot = 2 * np.einsum("nd,nd->n", g - m.attractor, m.f(g))
    assert (vdot < 0).all()


def test_objective_improves_on_the_warm_start_and_is_the_velocity_mse(fitted):
    d, m = fitted
    assert m.objective_ < m.objective_init_
    data = training_data(d[:4], subsample=FAST["subsample"])
    s2 = np.mean((data.x - data.target) ** 2)
    mse = np.mean(((m.f(data.x) - data.xdot) ** 2).sum(1)) / s2  # normalized units, recomputed
    assert m.objective_ == pytest.approx(mse, rel=1e-8)


def test_rollouts_from_random_starts_in_a_box_converge(fitted):
    d, m = fitted
    allx = np.vstack([x.x for x in d])
    lo, hi = allx.min(0), allx.max(0)
    rng = np.random.default_rng(0)
    x0 = rng.uniform(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo), size=(20, 2))
    run = m.rollout(x0, 0.01, 20000, tol=1.0)
    assert run.converged.all()


def test_likelihood_objective_is_the_joint_log_likelihood():
    d = oc.data.lasa("Sine")
    m = SEDS(objective="likelihood", **FAST).fit(d[:4])
    assert m.objective_ < m.objective_init_
    data = training_data(d[:4], subsample=FAST["subsample"])
    pri, mu, cov = m.joint_gmm()
    Z = np.hstack([data.x, data.xdot])
    dens = sum(p * multivariate_normal(mu[k], cov[k]).pdf(Z) for k, p in enumerate(pri))
    s = np.sqrt(np.mean((data.x - data.target) ** 2))
    # the objective is in normalized units: log p_data = log p_norm - 2 D log s
    assert np.mean(np.log(dens)) == pytest.approx(-m.objective_ - 4 * np.log(s), rel=1e-7)
    for A in m.A:
        assert np.linalg.eigvalsh(A + A.T).max() < 0


def test_multi_start_keeps_the_lowest_objective_and_bic_selects_k():
    from occtrl.ds.component_selection import elbow

    d = oc.data.lasa("Angle")
    one = SEDS(**FAST).fit(d[:4])
    many = SEDS(**{**FAST, "n_init": 3}).fit(d[:4])
    assert many.objectives_.shape == (3,)
    assert many.objectives_[0] == pytest.approx(one.objective_, rel=1e-9)  # start 0 is the single start
    assert many.objective_ == many.objectives_.min() <= one.objective_ + 1e-12
    sel = SEDS(**{**FAST, "n_components": "bic", "k_max": 8}).fit(d[:4])
    assert sel.n_components_ == elbow(sel.bic_) and sel.bic_.shape == (8,)
    assert sel.A.shape[0] == sel.n_components_ == sel.mixture_.priors.size
    with pytest.raises(InputError, match="n_components"):
        SEDS(n_components="aic")
    with pytest.raises(InputError, match="n_init"):
        SEDS(n_init=0)


def test_settings_are_checked_without_int():
    # issue 15 (catalogue): n_components=None/inf, subsample="abc", max_iter=-1 reached int()
    # or IPOPT
    for kw in (dict(n_components=None), dict(n_components=float("inf")), dict(n_components=2.5), dict(subsample="abc"),
               dict(max_iter=-1), dict(max_iter=10**30), dict(reg="abc")):
        with pytest.raises(InputError, match=next(iter(kw))):
            SEDS(**kw)


def _regression_problem(unstable: bool, seed: int = 0):
    rng = np.random.default_rng(seed)
    N, K, D = 200, 2, 2
    x = rng.normal(size=(N, D))
    logits = x @ rng.normal(size=(D, K)) * 2.0
    h = np.exp(logits - logits.max(1, keepdims=True))
    h /= h.sum(1, keepdims=True)
    A = np.array([[[-1.0, 2.0], [-2.5, -0.5]], [[-0.3, 0.0], [0.4, -2.0]]])
    if unstable:
        A[0, 0, 0] = 1.5  # sym part with a positive eigenvalue
    v = np.einsum("nk,kij,nj->ni", h, A, x) + 0.01 * rng.normal(size=(N, D))
    return h, x, v, A


def _mse(A, h, x, v):
    return float(np.mean(((np.einsum("nk,kij,nj->ni", h, A, x) - v) ** 2).sum(1)))


def test_stable_regression_recovers_stable_systems_as_least_squares():
    from occtrl.ds.seds import stable_regression

    h, x, v, A_true = _regression_problem(unstable=False)
    A = stable_regression(h, x, v, margin=1e-3)
    Z = (h[:, :, None] * x[:, None, :]).reshape(len(x), -1)
    lsq = np.linalg.lstsq(Z, v, rcond=None)[0].reshape(2, 2, 2).transpose(0, 2, 1)  # unconstrained optimum: feasible here
    np.testing.assert_allclose(A, lsq, atol=1e-6)
    np.testing.assert_allclose(A, A_true, atol=0.02)


def test_stable_regression_is_the_constrained_optimum():
    from scipy.optimize import minimize

    from occtrl.ds.seds import stable_regression

    h, x, v, _ = _regression_problem(unstable=True)
    margin = 0.05
    A = stable_regression(h, x, v, margin=margin)
    for Ak in A:
        assert np.linalg.eigvalsh(Ak + Ak.T).max() <= -2 * margin * (1 - 1e-9)

    def of(p):  # a second algorithm: BFGS over A_k = -(B B^T + margin I) + (S - S^T), every A feasible
        out = []
        for q in p.reshape(2, 4):
            B = np.array([[q[0], 0.0], [q[1], q[2]]])
            S = np.array([[0.0, -q[3]], [q[3], 0.0]])
            out.append(-(B @ B.T + margin * np.eye(2)) + S)
        return np.array(out)

    best = min((minimize(lambda p: _mse(of(p), h, x, v), np.random.default_rng(r).normal(size=8), method="BFGS",
                         options={"gtol": 1e-10, "maxiter": 5000}) for r in range(5)), key=lambda r: r.fun)
    assert _mse(A, h, x, v) <= best.fun + 1e-9
    assert _mse(A, h, x, v) == pytest.approx(best.fun, rel=1e-5)
    rng = np.random.default_rng(3)  # and no feasible perturbation does better
    for _ in range(50):
        P = A + 0.05 * rng.normal(size=A.shape)
        if all(np.linalg.eigvalsh(Pk + Pk.T).max() <= -2 * margin for Pk in P):
            assert _mse(P, h, x, v) >= _mse(A, h, x, v)


def test_stable_regression_margin_must_be_positive():
    from occtrl.ds.seds import stable_regression

    h, x, v, _ = _regression_problem(unstable=False)
    with pytest.raises(InputError, match="margin"):
        stable_regression(h, x, v, margin=0.0)
