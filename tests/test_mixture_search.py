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


def test_one_component_update_is_pibb_eq64():
    # K = 1: the mixture update is PI^BB's weighted average (eq. 64) of the same samples
    rng = np.random.default_rng(4)
    S = rng.normal(size=(12, 3))
    c = ((S - 0.5) ** 2).sum(1)
    fixed = CovarianceUpdate("adapt", learning_rate=1.0, floor=1e-12)
    mix = MixtureSearch(np.zeros(3), 1.0, n_samples=12, eliteness=7.0, covariance=fixed, max_components=1)
    mix.tell(S, c)
    w = np.exp(-7.0 * (c - c.min()) / (c.max() - c.min()))
    w /= w.sum()
    np.testing.assert_allclose(mix.mean, w @ S, rtol=1e-12)
    np.testing.assert_allclose(mix.cov, (w[:, None] * S).T @ S, rtol=1e-10)  # eps = theta - mu, mu = 0
    np.testing.assert_allclose(mix.priors, [1.0])


def test_each_option_is_refined_by_its_own_samples():
    # two components; the samples they drew (ask) refine each one by eq. 64 on those samples
    # alone, and the priors move halfway to the share of samples each explains
    mix = MixtureSearch(np.zeros(2), 0.01, n_samples=20, eliteness=5.0, max_components=2,
                        covariance=CovarianceUpdate("adapt", learning_rate=1.0, floor=1e-12), random_state=0)
    mix.means = np.array([A, B])
    mix.covs = np.array([0.01 * np.eye(2)] * 2)
    mix.priors = np.array([0.7, 0.3])
    mix.component_costs = np.full(2, np.inf)
    S = mix.ask()
    owner = mix._asked[1]
    c = two_options(S)
    mix.tell(S, c)
    assert mix.n_components == 2
    for k, centre in enumerate((A, B)):
        mine = owner == k
        w = np.exp(-5.0 * (c[mine] - c[mine].min()) / (c[mine].max() - c[mine].min()))
        w /= w.sum()
        np.testing.assert_allclose(mix.means[k], w @ S[mine], rtol=1e-12)
        e = S[mine] - centre
        np.testing.assert_allclose(mix.covs[k], (w[:, None] * e).T @ e, rtol=1e-9)
    share = np.bincount(owner, minlength=2) / 20
    np.testing.assert_allclose(mix.priors, 0.5 * np.array([0.7, 0.3]) + 0.5 * share, rtol=1e-12)
    np.testing.assert_allclose(mix.mean, mix.means[0])  # option A is the cheaper (0.05 less)
