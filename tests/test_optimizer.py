"""Every reward-weighted optimizer on a quadratic: the mean converges to the minimizer."""

import numpy as np
import pytest

from occtrl.exceptions import InputError
from occtrl.refine import CEM, CMAES, PI2, PIBB, CovarianceUpdate, MixtureSearch, PoWER, optimize

TARGET = np.array([1.0, -2.0, 0.5])


def quad(thetas):
    return ((np.atleast_2d(thetas) - TARGET) ** 2).sum(axis=1)


def quad_steps(thetas):
    d = (np.atleast_2d(thetas) - TARGET) ** 2
    return np.repeat(d.sum(axis=1, keepdims=True) / 5, 5, axis=1)  # 5 equal step costs


ADAPT = CovarianceUpdate("adapt", learning_rate=0.5, floor=1e-8)
MAKERS = {
    "CEM": lambda: CEM(np.zeros(3), 4.0, n_elite=5, n_samples=20, covariance=CovarianceUpdate("adapt", learning_rate=1.0, floor=1e-8), random_state=0),
    "PIBB": lambda: PIBB(np.zeros(3), 4.0, n_samples=20, covariance=ADAPT, random_state=0),
    "PIBB-mirrored": lambda: PIBB(np.zeros(3), 4.0, n_samples=20, covariance=ADAPT, mirrored=True, random_state=0),
    "PoWER": lambda: PoWER(np.zeros(3), 4.0, n_samples=20, n_best=10, covariance=ADAPT, random_state=0),
    "PI2": lambda: PI2(np.zeros(3), 4.0, n_samples=20, covariance=ADAPT, random_state=0),
    "CMAES": lambda: CMAES(np.zeros(3), 4.0, n_samples=10, random_state=0),
    "Mixture": lambda: MixtureSearch(np.zeros(3), 4.0, n_samples=20, covariance=ADAPT, random_state=0),
}


@pytest.mark.parametrize("name", list(MAKERS))
def test_converges_on_quadratic(name):
    opt = MAKERS[name]()
    res = optimize(opt, quad_steps if opt.needs_step_costs else quad, 60, vectorized=True, progress=False)
    np.testing.assert_allclose(opt.mean, TARGET, atol=2e-2)
    assert res.cost_of_mean[-1] < 1e-3 < res.cost_of_mean[0]
    assert np.linalg.eigvalsh(opt.cov).min() > 0


def test_identical_samples_pibb_update_is_closed_form():
    opt = PIBB(np.zeros(2), 1.0, eliteness=5.0, n_samples=4, covariance=CovarianceUpdate("fixed"))
    S = np.array([[1.0, 0.0], [0.0, 1.0], [2.0, 2.0], [1.0, 0.0]])
    c = np.array([1.0, 3.0, 2.0, 1.0])
    opt.tell(S, c)
    w = np.exp(-5.0 * (c - 1.0) / 2.0)
    np.testing.assert_allclose(opt.mean, (w / w.sum()) @ S, rtol=1e-14)
    # all samples identical: the mean moves exactly onto them
    opt2 = PIBB(np.zeros(2), 1.0, n_samples=3)
    opt2.tell(np.tile([0.3, -0.7], (3, 1)), [1.0, 2.0, 3.0])
    np.testing.assert_allclose(opt2.mean, [0.3, -0.7])


def test_tell_drops_nonfinite_and_validates():
    opt = PIBB(np.zeros(2), 1.0, n_samples=4)
    S = opt.ask()
    with pytest.warns(RuntimeWarning, match="1 rollout"):
        opt.tell(S, [1.0, np.nan, 2.0, 3.0])
    assert opt.history[-1]["dropped"] == 1 and np.all(np.isfinite(opt.mean))
    with pytest.raises(InputError, match="fewer than 2"):
        opt.tell(S, [np.nan, np.nan, np.nan, 1.0])
    with pytest.raises(InputError, match="zero-variance"):
        PIBB(np.zeros(2), 0.0)


def test_state_round_trip_reproduces_run():
    a = PoWER(np.zeros(3), 1.0, n_samples=6, random_state=3)
    optimize(a, quad, 3, vectorized=True, progress=False)
    state = a.get_state()
    b = PoWER(np.zeros(3), 1.0, n_samples=6, random_state=99)
    b.set_state(state)
    optimize(a, quad, 2, vectorized=True, progress=False)
    optimize(b, quad, 2, vectorized=True, progress=False)
    np.testing.assert_array_equal(a.mean, b.mean)


def test_pi2_update_is_eq65_by_explicit_loops():
    # eq. (65) written out with loops over t and n: per-step weights from the cost-to-go
    # (exponentiated, range-normalized per step), per-step means and covariances, averaged
    # with w_t = (T - t) / sum_s (T - s), t = 1..T
    rng = np.random.default_rng(3)
    N, T, P, h = 6, 5, 3, 4.0
    mean0 = rng.normal(size=P)
    opt = PI2(mean0, 1.0, eliteness=h, n_samples=N, covariance=CovarianceUpdate("adapt", learning_rate=1.0, floor=1e-12))
    S = mean0 + rng.normal(size=(N, P))
    C = rng.uniform(size=(N, T))
    opt.tell(S, C)
    mu, Sig = np.zeros(P), np.zeros((P, P))
    for t in range(T):
        go = np.array([sum(C[n, s] for s in range(t, T)) for n in range(N)])
        r = np.exp(-h * (go - go.min()) / (go.max() - go.min()))
        w = r / r.sum()
        wt = (T - (t + 1)) / sum(T - s for s in range(1, T + 1))
        mu += wt * sum(w[n] * S[n] for n in range(N))
        Sig += wt * sum(w[n] * np.outer(S[n] - mean0, S[n] - mean0) for n in range(N))
    np.testing.assert_allclose(opt.mean, mu, rtol=1e-12)
    np.testing.assert_allclose(opt.cov, Sig, rtol=1e-10)


def test_bad_mean_cov_samples_and_costs_are_named_errors():
    # issue 15 (catalogue): an empty mean gave a zero-size reduction, cov="abc" / None a raw
    # float() error or LinAlgError, n_samples=None int(), costs="abc" a raw ValueError
    for kw, match in [(dict(mean=np.zeros(0)), "mean"), (dict(cov="abc"), "cov"), (dict(cov=None), "cov"),
                      (dict(cov=np.nan), "cov"), (dict(n_samples=None), "n_samples"), (dict(n_samples=10**9), "n_samples")]:
        args = {"mean": np.zeros(3), "cov": 0.5, "n_samples": 6, **kw}
        with pytest.raises(InputError, match=match):
            PIBB(args.pop("mean"), args.pop("cov"), random_state=0, **args)
    opt = PIBB(np.zeros(3), 0.5, n_samples=6, random_state=0)
    samples = opt.ask()
    for costs in ("abc", None, [[1.0, 2.0], [3.0]], {"a": 1}):
        with pytest.raises(InputError, match="costs"):
            opt.tell(samples, costs)
