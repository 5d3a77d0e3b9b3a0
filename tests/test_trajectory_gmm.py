"""Tests of occtrl.models.trajectory_gmm (eq. 32-36)."""

import numpy as np
import pytest
import scipy.sparse as sp

from occtrl.exceptions import InputError
from occtrl.models import Reference, TrajectoryGMM
from occtrl.models.trajectory_gmm import (
    difference_operator,
    dynamic_features,
    dynamic_operator,
    trajectory_from_states,
)

# short EM runs on purpose: not reaching tol is expected here
pytestmark = pytest.mark.filterwarnings("ignore::occtrl.exceptions.ConvergenceWarning")

rng = np.random.default_rng(0)


def test_operator_is_kronecker_and_differentiates_polynomials():
    T, D, C, dt = 12, 3, 3, 0.1
    Phi = dynamic_operator(T, D, C, dt)
    assert sp.issparse(Phi) and Phi.shape == (D * C * T, D * T)
    np.testing.assert_array_equal(Phi.toarray(), np.kron(difference_operator(T, C, dt).toarray(), np.eye(D)))
    t = np.arange(T) * dt
    a = np.array([1.0, -2.0, 0.5])
    x = np.outer(t**2, a) + np.outer(t, [0.3, 0.0, 1.0])  # quadratic in time
    zeta = (Phi @ x.reshape(-1)).reshape(T, C, D)
    np.testing.assert_allclose(zeta[:, 0], x)
    # backward difference of a quadratic: (x_t - x_{t-1}) / dt = 2 a t - a dt + b, exact
    np.testing.assert_allclose(zeta[1:, 1], np.outer(2 * t[1:] - dt, a) + [0.3, 0.0, 1.0], rtol=1e-9)
    np.testing.assert_allclose(zeta[:, 2], np.broadcast_to(2 * a, (T, D)), rtol=1e-7)  # incl. borders ("shift")
    np.testing.assert_allclose(zeta[0, 1], zeta[1, 1])  # border: first complete stencil
    # "zero" border: as if x = 0 before the start
    zz = (dynamic_operator(T, D, C, dt, "zero") @ x.reshape(-1)).reshape(T, C, D)
    np.testing.assert_allclose(zz[0, 1], x[0] / dt)
    np.testing.assert_allclose(zz[2:], zeta[2:])
    # C = 1: the identity
    np.testing.assert_array_equal(dynamic_operator(T, D, 1, dt).toarray(), np.eye(D * T))
    feats = dynamic_features(x, C, dt)
    np.testing.assert_allclose(feats, zeta.reshape(T, C * D))


def _random_states(K, D, C):
    means = rng.normal(size=(K, D * C))
    B = rng.normal(size=(K, D * C, D * C))
    covs = B @ np.swapaxes(B, 1, 2) + 0.2 * np.eye(D * C)
    return means, covs


@pytest.mark.parametrize("C,border", [(2, "shift"), (3, "shift"), (3, "zero"), (4, "shift")])
def test_retrieval_equals_dense_weighted_least_squares(C, border):
    K, D, T, dt = 3, 2, 25, 0.3  # H's condition grows like dt^-2(C-1): keep it moderate
    means, covs = _random_states(K, D, C)
    states = np.sort(rng.integers(0, K, T))
    x, blocks, full = trajectory_from_states(means, covs, states, dt, C, border, scale=2.0, full_covariance=True)
    Phi = dynamic_operator(T, D, C, dt, border).toarray()
    W = np.zeros((D * C * T, D * C * T))
    for t, s in enumerate(states):
        W[t * D * C:(t + 1) * D * C, t * D * C:(t + 1) * D * C] = np.linalg.inv(covs[s])
    H = Phi.T @ W @ Phi
    x_ref = np.linalg.solve(H, Phi.T @ W @ means[states].reshape(-1))  # eq. 36
    np.testing.assert_allclose(x.reshape(-1), x_ref, rtol=1e-8, atol=1e-10)
    # the reference inverse itself carries a round-off of about cond(H) eps |H^-1|
    full_ref = 2.0 * np.linalg.inv(H)
    atol = 10.0 * np.linalg.cond(H) * np.finfo(float).eps * np.abs(full_ref).max()
    np.testing.assert_allclose(full, full_ref, rtol=1e-8, atol=atol)
    np.testing.assert_allclose(blocks[4], full[8:10, 8:10])


def test_C1_gives_stepwise_state_means():
    K, D, _T = 3, 2, 30
    means, covs = _random_states(K, D, 1)
    states = np.repeat([2, 0, 1], 10)
    x, blocks = trajectory_from_states(means, covs, states, 0.1, 1, scale=3.0)
    np.testing.assert_allclose(x, means[states], rtol=1e-12)
    np.testing.assert_allclose(blocks, 3.0 * covs[states], rtol=1e-10)


def test_C3_is_continuous_where_C1_jumps():
    D, _T, dt = 1, 60, 0.01
    # two states at 0 and 10 with zero-mean derivatives; the sequence switches at step 30
    for C in (1, 3):
        means = np.zeros((2, D * C))
        means[1, 0] = 10.0
        covs = np.stack([np.diag([0.01] + [1e4] * (C - 1))] * 2)
        x, _ = trajectory_from_states(means, covs, np.repeat([0, 1], 30), dt, C)
        jump = np.abs(np.diff(x[:, 0])).max()
        if C == 1:
            np.testing.assert_allclose(jump, 10.0)
        else:
            assert jump < 0.15 * 10.0  # the switch is spread over many steps
            assert np.abs(np.diff(x[:, 0], 2)).max() < 0.02 * 10.0  # and so is the velocity
            assert abs(x[0, 0]) < 0.5 and abs(x[-1, 0] - 10.0) < 0.5  # still reaches both states


def _demos(M=4, T=80):
    t = np.linspace(0, 1, T)
    return [np.column_stack([np.sin(2 * np.pi * t) + 0.02 * m, np.cos(np.pi * t) * (1 + 0.05 * m)]) for m in range(M)]


def test_trajectory_gmm_fit_and_reference(tmp_path):
    demos = _demos()
    dt = 1.0 / 79
    tg = TrajectoryGMM(8, n_derivatives=3, dt=dt, max_iter=50).fit(demos)
    states = tg.states_from_demo(demos[0])
    assert states.shape == (80,) and len(np.unique(states)) >= 4
    ref = tg.reference(states=states)
    assert isinstance(ref, Reference) and ref.mu.shape == (80, 2) and ref.dt == dt
    np.testing.assert_array_equal(ref.states, states)
    mean_demo = np.mean(demos, axis=0)
    assert np.abs(ref.mu - mean_demo).max() < 0.15
    # smoother than the step-wise C = 1 retrieval from the same states (positions part only)
    g = tg.gmm_
    x1, _ = trajectory_from_states(g.means_[:, :2], g.covariances_[:, :2, :2], states, dt, 1)
    assert np.abs(np.diff(ref.mu, axis=0)).max() < np.abs(np.diff(x1, axis=0)).max()
    tg.save(tmp_path / "tg.npz")
    back = TrajectoryGMM.load(tmp_path / "tg.npz")
    np.testing.assert_array_equal(back.reference(states=states).mu, ref.mu)
    assert "C=3" in repr(back)


def test_bad_input():
    means, covs = _random_states(2, 2, 3)
    with pytest.raises(InputError, match="states"):
        trajectory_from_states(means, covs, [0, 1, 2, 1], 0.1, 3)
    with pytest.raises(InputError, match="multiple of C"):
        trajectory_from_states(means[:, :5], covs[:, :5, :5], [0, 1, 1], 0.1, 3)
    with pytest.raises(InputError, match="C must be"):
        difference_operator(10, 0, 0.1)
    with pytest.raises(InputError, match="fewer than C"):
        difference_operator(2, 3, 0.1)
    with pytest.raises(InputError, match="border"):
        difference_operator(10, 2, 0.1, "wrap")
    with pytest.raises(InputError, match="positive definite"):
        trajectory_from_states(means, np.zeros_like(covs), [0, 1, 1], 0.1, 3)
    bad = _demos()
    bad[2][5, 1] = np.nan
    with pytest.raises(InputError, match="sequence 2.*sample 5"):
        TrajectoryGMM(3, dt=0.01).fit(bad)


def test_far_data_fit_and_out_of_range_rejected():
    far = [d + 1e9 for d in _demos()]
    demos = [d - 1e9 for d in far]  # exactly the far data moved back (float64 resolves 1e-7 at 1e9)
    base = TrajectoryGMM(3, dt=0.01, max_iter=20, tol=0).fit(demos)
    moved = TrajectoryGMM(3, dt=0.01, max_iter=20, tol=0).fit(far)
    states = base.states_from_demo(demos[0])
    np.testing.assert_array_equal(moved.states_from_demo(far[0]), states)
    np.testing.assert_allclose(moved.reference(states=states).mu - 1e9, base.reference(states=states).mu, atol=1e-5)
    with pytest.raises(InputError, match="spread over .* rescale"):
        TrajectoryGMM(3, dt=0.01).fit([1e160 * d for d in demos])
    with pytest.raises(InputError, match="give the state sequence"):
        base.reference(50)
    with pytest.raises(InputError, match="dt=0.02 s differs"):
        base.reference(states=states, dt=0.02)
    with pytest.raises(InputError, match="n_components must be an integer"):
        TrajectoryGMM(2.5)


def test_scale_and_time_step_ranges_are_checked():
    # issue 15 (catalogue): dt=1e-300 gave an infinite difference operator, scale=None a raw
    # TypeError, C=10**9 an endless build
    x = np.column_stack([np.linspace(0, 1, 20), np.linspace(0, 1, 20) ** 2])
    with pytest.raises(InputError, match="float64 range"):
        dynamic_features(x, 3, 1e-300)
    with pytest.raises(InputError, match="C must be"):
        dynamic_features(x, 10**9, 0.1)
    model = TrajectoryGMM(2, n_derivatives=2, dt=0.05).fit([x, x + 0.01])
    for scale in (None, "abc", 0.0, np.nan):
        with pytest.raises(InputError, match="scale"):
            model.reference(states=np.repeat([0, 1], 5), scale=scale)
