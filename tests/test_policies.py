import copy

import numpy as np
import pytest

import occtrl as oc
from occtrl.exceptions import InputError
from occtrl.refine import PIBB, CovarianceUpdate, optimize
from occtrl.refine.policies import DMPPolicy, ProMPPolicy

DEMOS = oc.data.lasa("Snake")


def quadratic_via_cost(via, step, y0, lam=1e-3):
    """|y_step - via|^2 + lam sum_t |y_t - y0_t|^2 (mm^2): quadratic in theta, as y is affine in it."""
    def cost(y):
        return ((y[:, step] - via) ** 2).sum(1) + lam * ((y - y0) ** 2).sum(axis=(1, 2))
    return cost


def _closed_form_optimum(pol, via, step, y0, lam=1e-3):
    """The trajectory map is affine, y(theta) = y(theta0) + M (theta - theta0): recover M from
    unit steps and minimize the quadratic cost by least squares."""
    P = pol.theta0.size
    E = pol.theta0 + np.vstack([np.zeros(P), np.eye(P)])
    Y = pol.trajectories(E).reshape(P + 1, -1)
    M = (Y[1:] - Y[0]).T  # (T D, P)
    T, D = y0.shape
    sel = np.zeros((D, T * D))
    sel[:, step * D : (step + 1) * D] = np.eye(D)
    A = np.vstack([sel @ M, np.sqrt(lam) * M])
    b = np.concatenate([via - sel @ Y[0], np.sqrt(lam) * (y0.ravel() - Y[0])])
    dtheta = np.linalg.lstsq(A, b, rcond=None)[0]
    theta = pol.theta0 + dtheta
    return theta, float(pol(theta[None])[0])


def test_dmp_trajectories_are_the_dmps_own_rollouts():
    dmp = oc.models.DMP(n_basis=10).fit(DEMOS[:1])
    pol = DMPPolicy(dmp, lambda y: y.sum(axis=(1, 2)), T=200)
    W = dmp.weights + np.random.default_rng(0).normal(size=(3, dmp.n_weights))
    other = copy.deepcopy(dmp)
    for b in range(3):
        other.weights = W[b]
        np.testing.assert_allclose(pol.trajectories(W)[b], other.rollout(T=200), atol=1e-10)
    np.testing.assert_allclose(pol(W), pol.trajectories(W).sum(axis=(1, 2)))


def test_dmp_weights_refined_to_the_closed_form_optimum():
    dmp = oc.models.DMP(n_basis=10).fit(DEMOS[:1])
    y0 = dmp.rollout(T=200)
    via = y0[100] + np.array([4.0, -3.0])  # 5 mm off the learned path
    pol = DMPPolicy(dmp, quadratic_via_cost(via, 100, y0), T=200)
    np.testing.assert_allclose(pol.trajectories(pol.theta0)[0], y0)
    theta_star, j_star = _closed_form_optimum(pol, via, 100, y0)
    assert pol(pol.theta0)[0] == pytest.approx(25.0)
    opt = PIBB(pol.theta0, 400.0, n_samples=12, covariance=CovarianceUpdate("adapt", learning_rate=0.3, floor=1e-3), random_state=0)
    optimize(opt, pol, 60, vectorized=True, progress=False)
    after = pol(opt.mean)[0]
    # the optimum is a lower bound, and the gap to it closes (the quadratic is ill-conditioned
    # in weight space: PI^BB gets within a few % of the initial gap in 60 updates)
    assert j_star - 1e-9 <= after <= j_star + 0.1 * (25.0 - j_star)
    np.testing.assert_allclose(dmp.rollout(T=200), y0)  # the DMP itself is unchanged


def test_promp_trajectories_and_exploration_are_the_promps_own():
    promp = oc.models.ProMP(n_basis=15).fit(DEMOS[:5])
    pol = ProMPPolicy(promp, lambda y: y.sum(axis=(1, 2)), T=100)
    np.testing.assert_allclose(pol.trajectories(pol.theta0)[0], promp.mean(100), atol=1e-9)
    # a shifted mean weight vector gives the ProMP's mean with those weights (eq. 31)
    shifted = copy.deepcopy(promp)
    theta = pol.theta0 + np.random.default_rng(1).normal(size=pol.theta0.size)
    shifted.mean_w = theta.reshape(np.shape(promp.mean_w))
    np.testing.assert_allclose(pol.trajectories(theta[None])[0], shifted.mean(100), atol=1e-9)
    # the exploration covariance induces the ProMP's own trajectory variance
    Phi = pol._Phi
    var = np.einsum("tk,kl,tl->t", np.kron(Phi, np.eye(promp.D_))[0::2], pol.exploration, np.kron(Phi, np.eye(promp.D_))[0::2])
    np.testing.assert_allclose(var, promp.mean_var(100, noise=False)[1][:, 0], rtol=1e-9, atol=1e-12)


def test_promp_mean_refined_to_the_closed_form_optimum():
    promp = oc.models.ProMP(n_basis=15).fit(DEMOS[:5])
    y0 = promp.mean(100)
    via = y0[50] + np.array([2.0, 2.0])
    pol = ProMPPolicy(promp, quadratic_via_cost(via, 50, y0), T=100)
    _, j_star = _closed_form_optimum(pol, via, 50, y0)
    before = pol(pol.theta0)[0]
    assert before == pytest.approx(8.0)
    opt = PIBB(pol.theta0, pol.exploration + 1e-3 * np.eye(pol.theta0.size), n_samples=12, random_state=1,
               covariance=CovarianceUpdate("adapt", learning_rate=0.3, floor=1e-6))
    optimize(opt, pol, 60, vectorized=True, progress=False)
    assert j_star - 1e-9 <= pol(opt.mean)[0] <= j_star + 0.1 * (before - j_star)


def test_bad_shapes():
    dmp = oc.models.DMP(n_basis=5).fit(DEMOS[:1])
    pol = DMPPolicy(dmp, lambda y: y.sum(axis=(1, 2)), T=50)
    with pytest.raises(InputError, match="expected"):
        pol(np.zeros((2, 3)))
    with pytest.raises(InputError, match="cost must be"):
        DMPPolicy(dmp, None)
