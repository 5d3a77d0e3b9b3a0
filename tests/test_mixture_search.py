import numpy as np

from occtrl.refine import PIBB, CovarianceUpdate, MixtureSearch, optimize

A, B = np.array([3.0, 0.0]), np.array([-3.0, 0.0])


def two_options(thetas):
    t = np.atleast_2d(thetas)
    return np.minimum(((t - A) ** 2).sum(1), ((t - B) ** 2).sum(1) + 0.05)


def run(seed):
    opt = MixtureSearch(np.zeros(2), 9.0, n_samples=30, max_components=4,
                        covariance=CovarianceUpdate("adapt", learning_rate=0.5, floor=1e-6), random_state=seed)
    optimize(opt, two_options, 40, vectorized=True, progress=False)
    return opt


def test_grows_to_keep_both_options_and_picks_the_better():
    found_both = 0
    for seed in range(5):
        opt = run(seed)
        d = [np.linalg.norm(opt.means - p, axis=1).min() for p in (A, B)]
        found_both += max(d) < 0.1
        np.testing.assert_allclose(opt.mean, A, atol=0.05)  # the better of the two options
    assert found_both == 5


def test_single_gaussian_keeps_only_one_option():
    # the property the mixture adds: a single search collapses onto one basin
    opt = PIBB(np.zeros(2), 9.0, n_samples=30, covariance=CovarianceUpdate("adapt", learning_rate=0.5, floor=1e-6), random_state=0)
    optimize(opt, two_options, 40, vectorized=True, progress=False)
    assert min(np.linalg.norm(opt.mean - A), np.linalg.norm(opt.mean - B)) < 0.05


def test_no_split_on_unimodal_cost():
    opt = MixtureSearch(np.zeros(3), 4.0, n_samples=30, random_state=0)
    optimize(opt, lambda t: ((np.atleast_2d(t) - 1.0) ** 2).sum(1), 30, vectorized=True, progress=False)
    assert opt.n_components == 1
