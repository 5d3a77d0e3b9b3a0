"""Tests of occtrl.models.tphsmm.TPHSMM."""

import warnings

import numpy as np
import pytest

from occtrl.exceptions import InputError
from occtrl.models import HSMM, Frames, Reference
from occtrl.models.tphsmm import TPHSMM


def _rot(a):
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


def _demo(start, a0, goal, a1, T=120):
    """A hand-over: leaves the start frame along its x axis, arrives in the goal frame along
    its x axis (a fixed shape in each frame, switched over the middle of the motion)."""
    s = np.linspace(0.0, 1.0, T)[:, None]
    w = 1.0 / (1.0 + np.exp(-(s - 0.5) / 0.05))
    u = np.hstack([4.0 * s, 0.5 * np.sin(np.pi * s)])  # seen from the start frame
    v = np.hstack([-4.0 * (1 - s), 0.5 * np.sin(np.pi * s)])  # seen from the goal frame
    x = (1 - w) * (start + u @ _rot(a0).T) + w * (goal + v @ _rot(a1).T)
    return x, Frames(np.stack([_rot(a0), _rot(a1)]), np.stack([start, goal]), names=["start", "goal"])


def _random_demo(rng):
    return _demo(rng.uniform(-0.5, 0.5, 2), rng.uniform(-0.5, 0.5), rng.uniform([3.5, -0.5], [4.5, 0.5]), rng.uniform(-0.5, 0.5))


def _dataset(M=8):
    rng = np.random.default_rng(0)
    demos, frames = [], []
    for _m in range(M):
        x, f = _random_demo(rng)
        demos.append(x + 0.002 * rng.standard_normal(x.shape))
        frames.append(f)
    return demos, frames


def test_new_frames_reproduced_and_frame_blind_hsmm_cannot():
    demos, frames = _dataset(12)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tp = TPHSMM(10, max_duration=60, reg=1e-5, max_iter=60).fit(demos, frames)
        blind = HSMM(10, max_duration=60, reg=1e-5, max_iter=60).fit(demos)
    rng = np.random.default_rng(5)
    for _ in range(4):
        x_new, f_new = _random_demo(rng)  # an unseen pair of frames
        ref = tp.reference(T=120, frames=f_new)
        assert isinstance(ref, Reference) and ref.mu.shape == (120, 2) and ref.states is not None
        extent = np.linalg.norm(np.ptp(x_new, axis=0))
        rms = np.sqrt(np.mean(np.sum((ref.mu - x_new) ** 2, axis=1))) / extent
        rms_blind = np.sqrt(np.mean(np.sum((blind.reference(T=120).mu - x_new) ** 2, axis=1))) / extent
        # a step-wise reference (Fig. 13) of 10 states follows the new motion within 6% RMS
        assert rms < 0.06 and rms < 0.5 * rms_blind, (rms, rms_blind)
        # the world Gaussians of the states sit where the new motion is while in them
        g = tp.predict_proba(x_new, f_new)
        wm, _ = tp.world_params(f_new)
        assert np.linalg.norm(wm - g.T @ x_new / g.sum(0)[:, None], axis=1).max() < 0.10 * extent


def test_one_identity_frame_is_the_hsmm():
    rng = np.random.default_rng(1)
    demos = [np.cumsum(rng.standard_normal((70, 2)), 0) * 0.2 for _ in range(3)]
    eye = Frames(np.eye(2)[None], np.zeros((1, 2)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tp = TPHSMM(3, max_duration=50, max_iter=10, tol=0.0).fit(demos, [eye] * 3)
        h = HSMM(3, max_duration=50, max_iter=10, tol=0.0).fit(demos)
    np.testing.assert_allclose(tp.log_likelihood_history_, h.log_likelihood_history_, rtol=1e-12)
    np.testing.assert_allclose(tp.means_[:, 0], h.means_, atol=1e-10)


def test_one_moved_frame_maps_back_in_closed_form():
    rng = np.random.default_rng(2)
    local = [np.cumsum(rng.standard_normal((60, 2)), 0) * 0.2 for _ in range(3)]
    A, b = 2.0 * _rot(0.7), np.array([3.0, -1.0])
    world = [z @ A.T + b for z in local]
    f = Frames(A[None], b[None])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tp = TPHSMM(3, max_duration=50, max_iter=8, tol=0.0).fit(world, [f] * 3)
        h = HSMM(3, max_duration=50, max_iter=8, tol=0.0).fit(local)
    # the same EM on the frame-local data (the log-likelihoods are of z, as in TP-GMM)
    np.testing.assert_allclose(tp.log_likelihood_history_, h.log_likelihood_history_, rtol=1e-10)
    w = tp.world(f)
    np.testing.assert_allclose(w.means_, h.means_ @ A.T + b, atol=1e-9)
    np.testing.assert_allclose(w.covariances_, A @ h.covariances_ @ A.T, atol=1e-9)
    np.testing.assert_allclose(tp.activation(80), h.activation(80), atol=1e-12)
    a = tp.activation(80, observations=world[0][:30], frames=f)
    np.testing.assert_allclose(a, h.activation(80, observations=local[0][:30]), atol=1e-10)
    win, act = None, None
    for t in range(30):
        win, act = tp.forward_step(win, world[0][t], f)
    np.testing.assert_allclose(act, a[29], atol=1e-10)


def test_moving_frames_reference_and_bad_input(tmp_path):
    demos, frames = _dataset()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tp = TPHSMM(4, max_duration=80, max_iter=5).fit(demos, frames)
    f = frames[0]
    moving = Frames(np.broadcast_to(f.A, (50,) + f.A.shape), np.broadcast_to(f.b, (50,) + f.b.shape))
    np.testing.assert_allclose(tp.reference(50, frames=moving).mu, tp.reference(50, frames=f).mu, atol=1e-10)
    with pytest.raises(InputError, match="8 demos but 5 Frames"):
        tp.fit(demos, frames[:5])
    with pytest.raises(InputError, match="frames over 50 steps for a horizon of T=40"):
        tp.reference(40, frames=moving)
    with pytest.raises(InputError, match="P=1, D=2 but the model has P=2"):
        tp.world(Frames(f.A[:1], f.b[:1]))
    with pytest.raises(InputError, match="singular"):
        Frames(np.zeros((2, 2, 2)), np.zeros((2, 2)))
    bad = [d.copy() for d in demos]
    bad[3][5, 1] = np.nan
    with pytest.raises(InputError, match=r"sequence 3.*sample 5, dimension 1"):
        TPHSMM(4).fit(bad, frames)
    X, states = tp.sample(60, random_state=1, frames=f)
    assert X.shape == (60, 2) and np.all(np.diff(states) >= 0)
    np.testing.assert_array_equal(tp.predict(demos[0], frames[0]), np.argmax(tp.predict_proba(demos[0], frames[0]), 1))
    np.testing.assert_allclose(tp.score_sequences(demos, frames).sum(), tp.score(demos, frames))
    np.testing.assert_allclose(tp.reference(states=states, frames=f).mu, tp.world(f).means_[states])
    tp.save(tmp_path / "tp.npz")
    tp2 = TPHSMM.load(tmp_path / "tp.npz")
    assert repr(tp2) == repr(tp) and "P=2" in repr(tp2)
    np.testing.assert_allclose(tp2.score(demos, frames), tp.score(demos, frames), rtol=1e-13)
