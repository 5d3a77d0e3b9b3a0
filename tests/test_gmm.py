"""Tests of occtrl.models.gmm.GMM (scikit-learn used only as a test reference)."""

import warnings

import numpy as np
import pytest
from scipy.stats import multivariate_normal
from sklearn.mixture import GaussianMixture

from occtrl.exceptions import DegenerateDataWarning, InputError, NotFittedError
from occtrl.models import GMM, Reference
from occtrl.models.init import kbins

# short EM runs on purpose: not reaching tol is expected here
pytestmark = pytest.mark.filterwarnings("ignore::occtrl.exceptions.ConvergenceWarning")

TYPES = ["full", "diag", "spherical", "tied"]


def _blobs(seed=0, n=150):
    rng = np.random.default_rng(seed)
    A = np.array([[1.0, 0.3, 0.0], [0.0, 0.5, 0.2], [0.1, 0.0, 0.8]])
    return np.vstack([rng.normal(size=(n, 3)) @ A * s + c for c, s in (([0, 0, 0], 1.0), ([4, 0, 1], 0.7), ([0, 5, 2], 1.3))])


def _sklearn_from(g0, ct, max_iter):
    cov = g0.covariances_
    prec = np.linalg.inv(cov) if ct in ("full", "tied") else 1.0 / cov
    sk = GaussianMixture(
        g0.n_components, covariance_type=ct, reg_covar=1e-6, max_iter=max_iter, tol=1e-300,
        weights_init=g0.weights_, means_init=g0.means_, precisions_init=prec,
    )
    return sk


@pytest.mark.parametrize("ct", TYPES)
def test_loglik_equals_sklearn_per_iteration(ct):
    X = _blobs()
    n_iter = 8
    g = GMM(3, ct, init="random", max_iter=n_iter, tol=0.0, random_state=1).fit(X)
    g0 = GMM(3, ct, init="random", max_iter=0, tol=0.0, random_state=1).fit(X)
    hist = np.array(g.log_likelihood_history_)
    assert hist.shape == (n_iter + 1,)
    for it in range(1, n_iter + 1):
        sk = _sklearn_from(g0, ct, it)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # sklearn's ConvergenceWarning
            sk.fit(X)
        # sklearn's lower bound at iteration it is the log-lik before its last M-step
        np.testing.assert_allclose(hist[it - 1], sk.lower_bound_ * len(X), rtol=1e-8)
    np.testing.assert_allclose(g.score(X), sk.score(X) * len(X), rtol=1e-8)
    np.testing.assert_allclose(g.means_, sk.means_, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(g.predict_proba(X), sk.predict_proba(X), atol=1e-8)
    np.testing.assert_allclose(g.bic(X), sk.bic(X), rtol=1e-8)
    np.testing.assert_allclose(g.aic(X), sk.aic(X), rtol=1e-8)
    np.testing.assert_array_equal(g.predict(X), sk.predict(X))


@pytest.mark.parametrize("ct", TYPES)
@pytest.mark.parametrize("init", ["kmeans++", "random"])
def test_em_monotone(ct, init):
    X = _blobs(seed=3)
    g = GMM(4, ct, init=init, max_iter=40, tol=0.0, random_state=2).fit(X)
    h = np.array(g.log_likelihood_history_)
    assert np.all(np.diff(h) >= -1e-9 * np.abs(h[:-1]))
    assert np.isclose(h[-1], g.score(X), rtol=1e-12)


def test_relative_tolerance_stops():
    X = _blobs()
    g = GMM(3, init="kmeans++", max_iter=500, tol=1e-6, random_state=0).fit(X)
    h = g.log_likelihood_history_
    assert g.converged_ and g.n_iter_ < 500 and len(h) == g.n_iter_ + 1
    assert abs(h[-1] - h[-2]) <= 1e-6 * abs(h[-2])
    assert abs(h[-2] - h[-3]) > 1e-6 * abs(h[-3])


@pytest.mark.parametrize("ct", TYPES)
def test_score_samples_is_mixture_density(ct):
    X = _blobs()
    g = GMM(3, ct, random_state=0, max_iter=5, tol=0).fit(X)
    cov = g.full_covariances_
    dens = sum(g.weights_[k] * multivariate_normal(g.means_[k], cov[k]).pdf(X) for k in range(3))
    np.testing.assert_allclose(g.score_samples(X), np.log(dens), rtol=1e-11)
    np.testing.assert_allclose(g.predict_proba(X).sum(1), 1.0, rtol=1e-12)


def test_kbins_init_uses_time_segments():
    rng = np.random.default_rng(0)
    seqs = [np.column_stack([np.linspace(0, 1, T), np.sin(np.linspace(0, 3, T)) + 0.01 * rng.normal(size=T)]) for T in (60, 75, 90)]
    g = GMM(5, init="kbins", max_iter=0).fit(seqs)
    np.testing.assert_allclose(g.means_, kbins(seqs, 5), rtol=1e-12)
    # the same with a stacked array and lengths
    g2 = GMM(5, init="kbins", max_iter=0).fit(np.vstack(seqs), lengths=[60, 75, 90])
    np.testing.assert_array_equal(g2.means_, g.means_)
    with pytest.raises(InputError, match="sequence 0.*fewer than K"):
        GMM(70, init="kbins").fit(seqs)


def test_given_init_forms():
    X = _blobs()
    g0 = GMM(3, random_state=0, max_iter=3, tol=0).fit(X)
    params = {"means": g0.means_, "weights": g0.weights_, "covariances": g0.covariances_}
    g = GMM(3, init=params, max_iter=0).fit(X)
    np.testing.assert_array_equal(g.means_, g0.means_)
    np.testing.assert_array_equal(g.covariances_, g0.covariances_)
    resp = g0.predict_proba(X)
    gr = GMM(3, init={"resp": resp}, max_iter=0).fit(X)
    np.testing.assert_allclose(gr.means_, resp.T @ X / resp.sum(0)[:, None], rtol=1e-12)
    gm = GMM(3, init=g0.means_, max_iter=0).fit(X)  # means only: nearest-mean partition
    assert np.isfinite(gm.covariances_).all()
    with pytest.raises(InputError, match="init means"):
        GMM(3, init={"means": np.zeros((2, 3))}).fit(X)
    with pytest.raises(InputError, match="init covariances"):
        GMM(3, "diag", init={"means": g0.means_, "covariances": np.ones((3, 3, 3))}).fit(X)


def test_sample_moments_and_reproducible():
    g = GMM.from_params([0.3, 0.7], [[0.0, 0.0], [5.0, 1.0]], [np.eye(2), [[2.0, 0.5], [0.5, 1.0]]])
    X, lab = g.sample(40000, random_state=0, return_labels=True)
    np.testing.assert_allclose(np.mean(lab == 1), 0.7, atol=0.01)
    np.testing.assert_allclose(X[lab == 1].mean(0), [5.0, 1.0], atol=0.03)
    np.testing.assert_allclose(np.cov(X[lab == 1].T), [[2.0, 0.5], [0.5, 1.0]], atol=0.05)
    np.testing.assert_array_equal(g.sample(10, random_state=3), g.sample(10, random_state=3))


def test_same_random_state_identical():
    X = _blobs()
    a = GMM(4, random_state=5, max_iter=20).fit(X)
    b = GMM(4, random_state=5, max_iter=20).fit(X)
    np.testing.assert_array_equal(a.means_, b.means_)
    np.testing.assert_array_equal(a.covariances_, b.covariances_)
    assert a.log_likelihood_history_ == b.log_likelihood_history_
    c = GMM(4, random_state=6, max_iter=20).fit(X)
    assert not np.array_equal(a.log_likelihood_history_, c.log_likelihood_history_)


def _finite(g):
    return all(np.isfinite(a).all() for a in (g.weights_, g.means_, g.covariances_, g.log_likelihood_history_))


@pytest.mark.parametrize("ct", TYPES)
def test_degenerate_more_components_than_points(ct):
    X = np.repeat(np.array([[1.0, 2.0], [3.0, 1.0], [0.0, 0.0]]), 20, axis=0)
    with pytest.warns(DegenerateDataWarning):
        g = GMM(5, ct, max_iter=30, random_state=0).fit(X)
    assert _finite(g) and np.isfinite(g.score_samples(X)).all()
    np.testing.assert_allclose(g.weights_.sum(), 1.0)


def test_degenerate_constant_dimension_and_identical_points():
    rng = np.random.default_rng(0)
    X = np.column_stack([rng.normal(size=200), np.full(200, 3.0), rng.normal(size=200)])
    with pytest.warns(DegenerateDataWarning, match="constant"):
        g = GMM(3, max_iter=30, random_state=0).fit(X)
    assert _finite(g)
    np.testing.assert_allclose(g.covariances_[:, 1, 1], 1e-6, rtol=1e-6)
    with pytest.warns(DegenerateDataWarning):
        g = GMM(2, max_iter=10, random_state=0).fit(np.ones((30, 2)))
    assert _finite(g)


def test_collapsing_component_reseeded():
    rng = np.random.default_rng(1)
    X = np.vstack([rng.normal(size=(100, 2)), np.tile([[6.0, 6.0]], (15, 1))])
    # start one component exactly on the repeated point: it collapses to reg
    init = {"means": [[0.0, 0.0], [1.0, 1.0], [6.0, 6.0]], "covariances": np.stack([np.eye(2)] * 3)}
    with pytest.warns(DegenerateDataWarning):
        g = GMM(3, init=init, max_iter=20, tol=0, random_state=0).fit(X)
    assert g.n_reseeded_ >= 1 and _finite(g)


def test_bad_input_errors():
    X = _blobs()
    bad = X.copy()
    bad[7, 2] = np.nan
    with pytest.raises(InputError, match="sequence 1.*sample 7, dimension 2"):
        GMM(2).fit([X, bad])
    g = GMM(2, random_state=0, max_iter=5).fit(X)
    with pytest.raises(InputError, match="D=2.*D=3"):
        g.score(X[:, :2])
    with pytest.raises(InputError, match="overlap"):
        g.regress(X[:, :2], in_dims=[0, 1], out_dims=[1, 2])
    with pytest.raises(InputError, match="out of range"):
        g.regress(X[:, :1], in_dims=[0], out_dims=[3])
    with pytest.raises(InputError, match="expected"):
        g.regress(X[:, :2], in_dims=[0], out_dims=[1, 2])
    with pytest.raises(NotFittedError):
        GMM(2).score(X)
    with pytest.raises(InputError, match="samples for"):
        GMM(10).fit(X[:5])
    with pytest.raises(InputError, match="init"):
        GMM(2, init="kmeans+")


def test_caller_arrays_unmodified():
    X = _blobs()
    X0 = X.copy()
    means = np.array([[0.0, 0, 0], [4, 0, 1], [0, 5, 2]])
    m0 = means.copy()
    g = GMM(3, init={"means": means}, max_iter=5).fit(X)
    q = X[:10, :1].copy()
    g.regress(q, [0], [1, 2])
    g.score(X)
    np.testing.assert_array_equal(X, X0)
    np.testing.assert_array_equal(means, m0)
    np.testing.assert_array_equal(q, X0[:10, :1])


@pytest.mark.parametrize("ct", TYPES)
def test_save_load_round_trip(tmp_path, ct):
    X = _blobs()
    g = GMM(3, ct, random_state=0, max_iter=10).fit(X)
    path = tmp_path / "gmm.npz"
    g.save(path)
    h = GMM.load(path)
    assert repr(h) == repr(g) and "K=3" in repr(h)
    assert h.score(X) == g.score(X)
    assert h.log_likelihood_history_ == g.log_likelihood_history_
    np.testing.assert_array_equal(h.regress(X[:5, :1], [0])[1], g.regress(X[:5, :1], [0])[1])
    # a model fitted from given parameters keeps them in its configuration
    gi = GMM(3, ct, init={"means": g.means_}, max_iter=2).fit(X)
    gi.save(path)
    assert GMM.load(path).score(X) == gi.score(X)


def test_reference_from_time():
    t = np.tile(np.linspace(0, 2, 100), 3)
    rng = np.random.default_rng(0)
    X = np.column_stack([t, np.sin(t) + 0.05 * rng.normal(size=t.size), np.cos(t) + 0.05 * rng.normal(size=t.size)])
    g = GMM(4, init="kbins", max_iter=50).fit(X, lengths=[100] * 3)
    ref = g.reference(T=50)
    assert isinstance(ref, Reference) and ref.mu.shape == (50, 2) and ref.Q.shape == (50, 2, 2)
    np.testing.assert_allclose(ref.dt, 2 / 49)
    mean, cov = g.regress(np.linspace(0, 2, 50), [0], [1, 2])
    np.testing.assert_allclose(ref.mu, mean)
    np.testing.assert_allclose(ref.Q, np.linalg.inv(cov + 1e-6 * np.eye(2)), rtol=1e-8)
    np.testing.assert_allclose(ref.mu[:, 0], np.sin(np.linspace(0, 2, 50)), atol=0.08)
    ref2 = g.reference(x_in=np.linspace(0, 2, 50), in_dims=[0], out_dims=[2])
    np.testing.assert_allclose(ref2.mu[:, 0], mean[:, 1])
    with pytest.raises(InputError, match="give T"):
        g.reference()


def test_convergence_warning_when_max_iter_reached():
    from occtrl.exceptions import ConvergenceWarning

    with pytest.warns(ConvergenceWarning, match="not converged after 2"):
        GMM(3, max_iter=2, tol=1e-12, random_state=0).fit(_blobs())


def test_recovers_known_mixture():
    true = GMM.from_params([0.2, 0.3, 0.5], [[0.0, 0.0], [6.0, 0.0], [0.0, 6.0]],
                           [[[1.0, 0.4], [0.4, 0.6]], np.eye(2) * 0.5, [[0.8, -0.3], [-0.3, 1.2]]])
    X = true.sample(6000, random_state=2)
    g = GMM(3, random_state=0, max_iter=300).fit(X)
    order = np.argsort(g.means_[:, 0] + 2 * g.means_[:, 1])  # match components: (0,0), (6,0), (0,6)
    np.testing.assert_allclose(g.weights_[order], true.weights_, atol=0.02)
    np.testing.assert_allclose(g.means_[order], true.means_, atol=0.06)
    np.testing.assert_allclose(g.covariances_[order], true.covariances_, atol=0.08)


def _valid(g):
    """Finite parameters, weights on the simplex, positive definite covariances."""
    if not _finite(g) or not np.isclose(g.weights_.sum(), 1.0) or (g.weights_ < 0).any():
        return False
    return bool(np.linalg.eigvalsh(g.full_covariances_).min() > 0)


@pytest.mark.parametrize("ct", TYPES)
@pytest.mark.parametrize("init", ["random", "kmeans++", "kbins"])
@pytest.mark.parametrize("reg", [0.0, 1e-6])
def test_identical_points_give_a_finite_valid_model(ct, init, reg):
    X = np.full((30, 2), 3.5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        g = GMM(3, ct, init=init, reg=reg, max_iter=20, random_state=0).fit(X)
    assert _valid(g) and np.isfinite(g.score_samples(X)).all()
    np.testing.assert_allclose(g.means_, 3.5, rtol=1e-12)


@pytest.mark.parametrize("K", [2, 3])
@pytest.mark.parametrize("init", ["random", "kmeans++"])
@pytest.mark.parametrize("values", [(0.0, 1.0), (0.1, 0.3), (1e3, 1e3 + 1.0), (-5.0, 5.0)])
def test_tied_covariance_on_two_valued_data_is_positive(K, init, values):
    x = np.repeat(values, 100)[:, None]
    for reg in (0.0, 1e-6):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            g = GMM(K, "tied", init=init, reg=reg, max_iter=30, random_state=0).fit(x)
        assert _valid(g), (reg, g.covariances_)
        # the tied covariance is the within-component spread plus reg, never below reg
        assert g.covariances_[0, 0] >= reg


@pytest.mark.parametrize("ct", TYPES)
def test_data_far_from_the_origin_fit_as_well_as_centered_data(ct):
    """Diag/spherical/tied covariances from E[x^2] - mu^2 lose every digit at 1e12: the fit
    of X + 1e12 must equal the fit of X moved by 1e12 (equivariance)."""
    Xb = _blobs() + 1e12
    X = Xb - 1e12  # exactly the data moved back (float64 resolves 1e-4 at 1e12)
    a = GMM(3, ct, max_iter=20, tol=0, random_state=0).fit(X)
    b = GMM(3, ct, max_iter=20, tol=0, random_state=0).fit(Xb)
    np.testing.assert_allclose(b.means_ - 1e12, a.means_, atol=1e-3)
    np.testing.assert_allclose(b.covariances_, a.covariances_, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(b.log_likelihood_history_, a.log_likelihood_history_, rtol=1e-9)
    # the fitted means are stored at 1e12, to the float64 resolution there (2.4e-4)
    np.testing.assert_allclose(b.score_samples(Xb), a.score_samples(X), atol=2e-3)


def test_from_params_rejects_indefinite_or_non_finite_covariance():
    with pytest.raises(InputError, match="component 1 is not positive definite"):
        GMM.from_params([0.5, 0.5], np.zeros((2, 2)), np.stack([np.eye(2), -np.eye(2)]))
    with pytest.raises(InputError, match="component 0 has a non-positive variance"):
        GMM.from_params([1.0], np.zeros((1, 2)), np.array([[0.0, 1.0]]), covariance_type="diag")
    with pytest.raises(InputError, match="not symmetric"):
        GMM.from_params([1.0], np.zeros((1, 2)), np.array([[[1.0, 0.5], [0.0, 1.0]]]))
    with pytest.raises(InputError, match="non-finite"):
        GMM.from_params([1.0], np.zeros((1, 2)), np.array([[[1.0, np.nan], [np.nan, 1.0]]]))
    with pytest.raises(InputError, match="weights"):
        GMM.from_params([np.nan], np.zeros((1, 2)), np.eye(2)[None])


def test_sizes_and_priors_validated():
    g = GMM(2, random_state=0, max_iter=5).fit(_blobs())
    for n in (2.5, 0, None, float("inf")):
        with pytest.raises(InputError, match="n must be an integer"):
            g.sample(n)
    for T in (2.5, 0, float("nan")):
        with pytest.raises(InputError, match="T must be an integer"):
            g.reference(T, in_dims=[0])
    with pytest.raises(InputError, match="T=5 but x_in has 3 queries"):
        g.reference(5, x_in=np.zeros(3))
    with pytest.raises(InputError, match="finite and non-negative"):
        g.regress(np.zeros(3), [0], priors=[np.nan, 1.0])
    with pytest.raises(InputError, match="positive sum"):
        g.regress(np.zeros(3), [0], priors=[0.0, 0.0])
    # per-query priors: one fully weighted component gives its own conditional
    mean, _ = g.regress(np.zeros((2, 1)), [0], [1], priors=np.eye(2))
    for k in range(2):
        ref, _ = GMM.from_params([1.0], g.means_[k : k + 1], g.covariances_[k : k + 1]).regress(np.zeros((1, 1)), [0], [1])
        np.testing.assert_allclose(mean[k], ref[0], rtol=1e-12)


def test_load_names_the_file(tmp_path):
    from occtrl.exceptions import DataFileError

    bad = tmp_path / "corrupt.npz"
    bad.write_bytes(b"PK\x03\x04 not a zip archive")
    with pytest.raises(DataFileError, match="corrupt.npz"):
        GMM.load(bad)
    np.savez(tmp_path / "other.npz", a=np.zeros(2))
    with pytest.raises(DataFileError, match="other.npz: not a saved occtrl model"):
        GMM.load(tmp_path / "other.npz")
    with pytest.raises(DataFileError, match="missing.npz"):
        GMM.load(tmp_path / "missing.npz")
    g = GMM(2, random_state=0, max_iter=2).fit(_blobs())
    g.save(tmp_path / "g.npz")
    with np.load(tmp_path / "g.npz") as f:
        parts = {k: f[k] for k in f.files if k != "weights"}
    np.savez(tmp_path / "partial.npz", **parts)
    with pytest.raises(DataFileError, match="partial.npz: invalid GMM data"):
        GMM.load(tmp_path / "partial.npz")


def test_queries_beyond_1e150_are_named_not_minus_inf():
    # issue 15 (catalogue): score/predict of data at 1e160 returned -inf / NaN silently
    rng = np.random.default_rng(0)
    gmm = GMM(2, random_state=0).fit(rng.normal(size=(40, 2)))
    for f in (gmm.score, gmm.predict, gmm.score_samples):
        with pytest.raises(InputError, match="X: value 1e\\+160"):
            f(np.array([[1e160, 0.0]]))


def test_ragged_lengths_are_named():
    # issue 15 (catalogue): ragged lengths gave numpy's "inhomogeneous shape" error
    X = np.random.default_rng(0).normal(size=(20, 2))
    with pytest.raises(InputError, match="lengths must be"):
        GMM(2, random_state=0).fit(X, lengths=[[1.0, 2.0], [3.0]])


def test_defaults_and_settings_are_named():
    g = GMM()
    assert (g.n_components, g.reg, g.max_iter, g.tol, g.verbose) == (1, 1e-6, 100, 1e-6, False)
    with pytest.raises(InputError, match=r"^n_components must"):
        GMM(0)
    with pytest.raises(InputError, match=r"^reg must be finite and >= 0 \(squared data units\)"):
        GMM(reg=-1.0)


@pytest.mark.parametrize("ct", ["full", "diag", "spherical", "tied"])
def test_from_params_state_and_checks(ct):
    # weights normalized, parameters kept, the fitted state of a model never fitted by EM;
    # every check names what is wrong (shapes, signs, definiteness, symmetry)
    K, D = 2, 3
    means = np.array([[0.0, 1.0, 2.0], [3.0, 4.0, 5.0]])
    cov = {"full": np.stack([np.eye(D), 2 * np.eye(D)]), "diag": np.ones((K, D)), "spherical": np.ones(K), "tied": np.eye(D)}[ct]
    g = GMM.from_params([1.0, 3.0], means, cov, covariance_type=ct, reg=0.5, data_range=([0.0] * 3, [1.0] * 3))
    np.testing.assert_allclose(g.weights_, [0.25, 0.75], rtol=1e-15)
    np.testing.assert_array_equal(g.means_, means)
    np.testing.assert_array_equal(g.covariances_, cov)
    assert g.reg == 0.5 and g.covariance_type == ct and g.n_features_ == D
    np.testing.assert_array_equal(g.data_min_, 0.0)
    np.testing.assert_array_equal(g.data_max_, 1.0)
    assert (g.n_iter_, g.converged_, g.n_reseeded_, g.log_likelihood_history_) == (0, False, 0, [])
    assert np.isnan(GMM.from_params(None, means, cov, covariance_type=ct).data_min_).all()
    np.testing.assert_allclose(GMM.from_params(None, means, cov, covariance_type=ct).weights_, 0.5)
    for kwargs, match in [(dict(weights=[1.0, -1.0]), "^init weights"), (dict(weights=[0.0, 0.0]), "^init weights"),
                          (dict(weights=[1.0, 2.0, 3.0]), "^init weights"), (dict(means=np.zeros(3)), "^means"),
                          (dict(covariances=np.ones(5)), "^init covariances: expected shape")]:
        args = dict(weights=[1.0, 1.0], means=means, covariances=cov) | kwargs
        with pytest.raises(InputError, match=match):
            GMM.from_params(args["weights"], args["means"], args["covariances"], covariance_type=ct)
    GMM.from_params([0.0, 1.0], means, cov, covariance_type=ct)  # a zero weight is allowed
    bad = np.array(cov, dtype=float)
    if ct in ("diag", "spherical"):
        bad[(1,) + (0,) * (bad.ndim - 1)] = 0.0
        match = "^covariances: component 1 has a non-positive variance"
    elif ct == "full":
        bad[1] = np.diag([1.0, -1.0, 1.0])
        match = "^covariances: component 1 is not positive definite"
    else:
        bad = np.diag([1.0, -1.0, 1.0])
        match = "^covariances: component 0 is not positive definite"
    with pytest.raises(InputError, match=match):
        GMM.from_params(None, means, bad, covariance_type=ct)
    if ct in ("full", "tied"):
        asym = np.array(cov, dtype=float)
        asym[..., 0, 1] += 1.5e-8  # above 1e-8 x max(1, |C|) = 1e-8 (|C| <= 2 here: not for full's component 1)
        with pytest.raises(InputError, match="is not symmetric"):
            GMM.from_params(None, means, asym, covariance_type=ct)
        ok = 100.0 * np.array(cov, dtype=float)
        ok[..., 0, 1] += 5e-7  # below 1e-8 x 100: accepted
        GMM.from_params(None, means, ok, covariance_type=ct)
