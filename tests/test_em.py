"""Tests of occtrl.models.em: one EM engine under GMM, TP-GMM, HMM, HSMM and TP-HSMM."""

import warnings

import numpy as np
import pytest

from occtrl.exceptions import ConvergenceWarning, InputError
from occtrl.models import GMM, HMM, HSMM, TPGMM, TPHSMM, Frames
from occtrl.models.em import EMModel, normalization

CLASSES = [GMM, TPGMM, HMM, HSMM, TPHSMM]


def _walks(seed=0, lengths=(60, 80, 70), D=2):
    rng = np.random.default_rng(seed)
    return [0.4 * rng.standard_normal((n, D)).cumsum(0) for n in lengths]


def _identity_frames(seqs):
    D = seqs[0].shape[1]
    return [Frames(np.eye(D)[None], np.zeros((1, D))) for _ in seqs]


def _fit(cls, seqs, **kw):
    model = cls(3, random_state=0, **kw)
    if cls in (TPGMM, TPHSMM):
        return model.fit(seqs, _identity_frames(seqs))
    return model.fit(seqs)


def test_every_model_is_an_em_model():
    assert all(issubclass(c, EMModel) for c in CLASSES)


@pytest.mark.parametrize("cls", CLASSES)
@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"max_iter": 2.5}, "max_iter must be an integer >= 0, got 2.5"),
        ({"max_iter": -1}, "max_iter must be an integer >= 0"),
        ({"max_iter": float("inf")}, "max_iter must be an integer"),
        ({"tol": float("nan")}, "tol must be finite and >= 0"),
        ({"tol": -1e-3}, "tol must be finite and >= 0"),
        ({"tol": "1e-3"}, "tol must be a finite number"),
        ({"reg": -1.0}, "reg must be finite and >= 0"),
        ({"reg": float("inf")}, "reg must be finite and >= 0"),
        ({"random_state": "seed"}, "random_state must be None"),
        ({"random_state": -3}, "random_state must be None"),
    ],
)
def test_settings_validated_the_same_way_everywhere(cls, kwargs, match):
    with pytest.raises(InputError, match=match):
        cls(3, **kwargs)


@pytest.mark.parametrize("cls", CLASSES)
@pytest.mark.parametrize("n", [2.5, float("inf"), float("nan"), None, True, "3", 0, -2])
def test_number_of_components_is_an_integer_never_truncated(cls, n):
    with pytest.raises(InputError, match="must be an integer >= 1"):
        cls(n)


@pytest.mark.parametrize("cls", CLASSES)
def test_integral_values_accepted(cls):
    m = cls(np.int64(3), max_iter=4.0)
    name = "n_states" if cls in (HMM, HSMM, TPHSMM) else "n_components"
    assert getattr(m, name) == 3 and m.max_iter == 4 and isinstance(m.max_iter, int)


@pytest.mark.parametrize("cls", CLASSES)
def test_one_stopping_rule(cls):
    """Converged exactly when |L_i - L_{i-1}| <= tol max(1, |L_{i-1}|), at the first such i."""
    seqs = _walks(1)
    tol = 1e-4
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = _fit(cls, seqs, max_iter=300, tol=tol)
    h = np.asarray(m.log_likelihood_history_)
    assert m.converged_ and len(h) == m.n_iter_ + 1
    change = np.abs(np.diff(h)) <= tol * np.maximum(1.0, np.abs(h[:-1]))
    assert change[-1] and not change[:-1].any()
    full = _fit(cls, seqs, max_iter=len(h) - 1, tol=0.0)  # tol = 0: exactly max_iter iterations, same path
    np.testing.assert_allclose(full.log_likelihood_history_, h, rtol=1e-12)


@pytest.mark.parametrize("cls", CLASSES)
def test_convergence_warning_from_every_model(cls):
    seqs = _walks(2)
    with pytest.warns(ConvergenceWarning, match=rf"{cls.__name__}.fit: not converged after 2 iterations"):
        _fit(cls, seqs, max_iter=2, tol=1e-14)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConvergenceWarning)
        _fit(cls, seqs, max_iter=2, tol=0.0)  # tol = 0: no convergence test, no warning
        _fit(cls, seqs, max_iter=0, tol=1e-3)  # no iteration asked: none


@pytest.mark.parametrize("cls", CLASSES)
def test_results_do_not_depend_on_units_or_origin(cls):
    """EM is equivariant: x -> a x + b maps means, scales covariances by a^2 and shifts the
    log-likelihood by -N D log a (the change of variables), for a and b far outside the
    data's own range (a = 2^40, b = 1e12: squares of the raw data lose every digit)."""
    seqs = _walks(3)
    a, b = 2.0**40, 1e12
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        ref = _fit(cls, seqs, max_iter=15, tol=0.0, reg=1e-6)
        moved = _fit(cls, [a * s + b for s in seqs], max_iter=15, tol=0.0, reg=1e-6 * a**2)
    N, D = sum(len(s) for s in seqs), seqs[0].shape[1]
    np.testing.assert_allclose(moved.log_likelihood_history_, np.asarray(ref.log_likelihood_history_) - N * D * np.log(a), rtol=1e-9)
    np.testing.assert_allclose((moved.means_ - b) / a, ref.means_, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(moved.covariances_ / a**2, ref.covariances_, rtol=1e-6, atol=1e-12)


@pytest.mark.parametrize("cls", CLASSES)
def test_spread_beyond_float_range_rejected(cls):
    seqs = [1e160 * s for s in _walks(4)]
    with pytest.raises(InputError, match="spread over .* rescale the data"):
        _fit(cls, seqs)


def test_normalization_is_a_power_of_two_and_centers_only_far_data():
    X = np.array([[1.0, -3.0], [2.0, 5.0]])
    c, s = normalization(X)
    assert np.all(c == 0) and s == 4.0  # max |x| = 5 in [4, 8)
    c, s = normalization(X + 1e6)
    np.testing.assert_array_equal(c, X.mean(0) + 1e6)
    assert s == 4.0  # max |x - c| = 4 in [4, 8)
    assert normalization(np.ones((5, 3))) == (pytest.approx(np.ones(3)), 1.0)
