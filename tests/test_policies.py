import numpy as np
import pytest

import occtrl as oc
from occtrl.exceptions import InputError
from occtrl.refine import PIBB, CovarianceUpdate, optimize
from occtrl.refine.policies import DMPPolicy, ProMPPolicy

DEMOS = oc.data.lasa("Snake")


def via_cost(via, step):
    def cost(y):  # distance (mm) to a via-point at one step, plus a small smoothness term
        return np.linalg.norm(y[:, step] - via, axis=1) + 1e-4 * (np.diff(y, 2, axis=1) ** 2).sum(axis=(1, 2))
    return cost


def test_dmp_weights_are_refined_to_pass_a_via_point():
    dmp = oc.models.DMP(n_basis=10).fit(DEMOS[:1])
    y0 = dmp.rollout(T=200)
    via = y0[100] + np.array([4.0, -3.0])  # 5 mm off the learned path
    pol = DMPPolicy(dmp, via_cost(via, 100), T=200)
    np.testing.assert_allclose(pol.trajectories(pol.theta0)[0], y0)
    before = pol(pol.theta0)[0]
    opt = PIBB(pol.theta0, 25.0, n_samples=12, covariance=CovarianceUpdate("adapt", learning_rate=0.3, floor=1e-3), random_state=0)
    optimize(opt, pol, 40, vectorized=True, progress=False)
    after = pol(opt.mean)[0]
    assert after < 0.2 * before
    assert np.linalg.norm(pol.trajectories(opt.mean)[0, 100] - via) < 1.0
    np.testing.assert_allclose(dmp.rollout(T=200), y0)  # the DMP itself is unchanged


def test_promp_mean_refined_along_the_demonstrated_variations():
    promp = oc.models.ProMP(n_basis=15).fit(DEMOS[:5])
    via = promp.mean(100)[50] + np.array([2.0, 2.0])
    pol = ProMPPolicy(promp, via_cost(via, 50), T=100)
    np.testing.assert_allclose(pol.trajectories(pol.theta0)[0], promp.mean(100), atol=1e-9)
    before = pol(pol.theta0)[0]
    opt = PIBB(pol.theta0, pol.exploration + 1e-3 * np.eye(pol.theta0.size), n_samples=12, random_state=1,
               covariance=CovarianceUpdate("adapt", learning_rate=0.3, floor=1e-6))
    optimize(opt, pol, 40, vectorized=True, progress=False)
    assert pol(opt.mean)[0] < 0.3 * before


def test_bad_shapes():
    dmp = oc.models.DMP(n_basis=5).fit(DEMOS[:1])
    pol = DMPPolicy(dmp, lambda y: y.sum(axis=(1, 2)), T=50)
    with pytest.raises(InputError, match="expected"):
        pol(np.zeros((2, 3)))
    with pytest.raises(InputError, match="cost must be"):
        DMPPolicy(dmp, None)
