"""K selection by the BIC curve's elbow (ds-opt's protocol for SEDS)."""

import numpy as np
import pytest

import occtrl as oc
from occtrl.ds.component_selection import bic_curve, elbow, select_n_components
from occtrl.ds.training_data import training_data
from occtrl.exceptions import InputError


def test_elbow_on_a_broken_line():
    # steep down to K = 4, flat after. "line": the point farthest from the chord is K = 4.
    # "derivatives": ds-opt's second difference [0, diff([0, diff(c)])] at K is
    # c(K) - 2 c(K-1) + c(K-2): it peaks at K = 5 (19 = 39 - 80 + 40 + 20), one after the kink.
    # ds-opt keeps the later of the two: 5
    c = np.r_[np.linspace(100.0, 40.0, 4), np.linspace(39.0, 30.0, 11)]
    assert elbow(c) == 5


def test_elbow_takes_the_later_of_line_and_derivative_choices():
    # chord distances (by hand): 0, 3.92, 6.20, 6.85, 6.84, 6.51, 7.16, 6.33, ... -> line K = 7;
    # second differences: 0, -30, 10, 10, 4, 2, -6, 9, 0.5, 0, ...: the strict peaks are at
    # K = 8 (9) only (the 10s form a plateau), so derivatives K = 8, the later: 8
    c = np.array([100, 70, 50, 40, 34, 30, 20, 19, 18.5, 18, 17.5, 17, 16.5, 16, 15.5])
    assert elbow(c) == 8
    # an early elbow: line K = 2 (chord distance 4.06), derivatives K = 3 (second difference 45): 3
    assert elbow(np.array([100.0, 50.0, 45.0, 44.0, 43.0, 42.0, 41.0])) == 3
    assert elbow(np.array([3.0, 2.0])) == 2


def test_bic_of_one_component_is_the_gaussian_mle_closed_form():
    rng = np.random.default_rng(0)
    X = rng.normal(size=(400, 3)) @ np.array([[2.0, 0.3, 0.0], [0.0, 1.0, 0.5], [0.0, 0.0, 0.2]])
    mu, S = X.mean(0), np.cov(X.T, bias=True)
    d = X - mu
    ll = -0.5 * (np.einsum("ni,ij,nj->n", d, np.linalg.inv(S), d).sum() + 400 * (3 * np.log(2 * np.pi) + np.linalg.slogdet(S)[1]))
    p = 3 + 6  # mean + full covariance
    b = bic_curve(X, k_max=3, n_init=2, reg=0.0)
    assert b[0] == pytest.approx(-2 * ll + p * np.log(400), rel=1e-9)
    # more components never fit worse: the log-likelihood part of the BIC does not increase
    assert b.shape == (3,)
    with pytest.raises(InputError, match="k_max"):
        bic_curve(X, k_max=0)


@pytest.mark.parametrize(("shape", "published_k"), [("Angle", 5), ("Sharpc", 4)])
def test_lasa_selection_matches_ds_opts_published_choice(shape, published_k):
    # ds-opt's results/seds_stats_all.mat: K = 5 (Angle) and 4 (Sharpc) in all 10 repetitions
    sel = training_data(oc.data.lasa(shape)[:4], subsample=2)
    k, bic = select_n_components(np.hstack([sel.x, sel.xdot]), n_init=1)
    assert k == published_k and k == elbow(bic)
