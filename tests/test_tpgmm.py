"""Tests of occtrl.models.frames and occtrl.models.tpgmm."""

import warnings

import numpy as np
import pytest

from occtrl.exceptions import InputError
from occtrl.models import GMM, TPGMM, Frames, Reference, product_of_frames
from occtrl.models.gaussian import gaussian_product

# EM runs are short on purpose: not reaching tol is expected
pytestmark = pytest.mark.filterwarnings("ignore::occtrl.exceptions.ConvergenceWarning")

T = 100
S = np.linspace(0.0, 1.0, T)


def rot(a):
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


# ---------------------------------------------------------------- generators
def moving_target(rng):
    """A reach to an object that moves during the demonstration (frame 0, moving) from a
    start pose (frame 1, static). The motion is exact in the moving frame."""
    c = rng.uniform([1.0, -0.5], [2.0, 0.5])
    vel = rng.uniform([-0.5, -0.5], [0.5, 0.5])
    a0, om = rng.uniform(-0.6, 0.6), rng.uniform(-0.5, 0.5)
    b = c + S[:, None] * vel
    R = np.stack([rot(a0 + om * s) for s in S])
    u = np.column_stack([-1.5 * (1 - S) + 0.2 * np.sin(2 * np.pi * S), 0.6 * (1 - S) * np.sin(np.pi * S) + 0.4 * (1 - S)])
    x = b + np.einsum("tij,tj->ti", R, u)
    R_start = rot(rng.uniform(-1, 1))
    frames = Frames.from_poses(
        np.stack([R, np.broadcast_to(R_start, R.shape)], axis=1),
        np.stack([b, np.broadcast_to(x[0], b.shape)], axis=1),
        names=["object", "start"],
    )
    return np.column_stack([S, x]), frames


W = 1.0 / (1.0 + np.exp(-(S[:, None] - 0.5) / 0.05))
U = np.column_stack([4.0 * S, 0.5 * np.sin(np.pi * S)])
V = np.column_stack([-4.0 * (1 - S), 0.5 * np.sin(np.pi * S)])


def handover(rng):
    """Leave a start frame along its x axis, arrive at an end frame along its x axis."""
    p1, a1 = rng.uniform(-0.5, 0.5, 2), rng.uniform(-0.5, 0.5)
    p2, a2 = rng.uniform([3.5, -0.5], [4.5, 0.5]), rng.uniform(-0.5, 0.5)
    x = (1 - W) * (p1 + U @ rot(a1).T) + W * (p2 + V @ rot(a2).T)
    frames = Frames.from_poses(np.stack([rot(a1), rot(a2)]), np.stack([p1, p2]), names=["start", "end"])
    return np.column_stack([S, x]), frames


def _fit(gen, M, K, seed=0, noise=0.002):
    rng = np.random.default_rng(seed)
    demos, frames = [], []
    for m in range(M):
        x, f = gen(rng)
        x[:, 1:] += noise * rng.normal(size=(T, 2))
        demos.append(x)
        frames.append(Frames(f.A, f.b, f.names, demo=m))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return TPGMM(K, max_iter=200, reg=1e-5).fit(demos, frames), demos, frames


def _rel_err(mu, truth):
    extent = np.linalg.norm(truth.max(0) - truth.min(0))
    return np.linalg.norm(mu - truth, axis=1) / extent


def test_moving_frames_reproduced_for_new_frames():
    tp, demos, _ = _fit(moving_target, M=6, K=6)
    rng = np.random.default_rng(42)
    for _ in range(5):
        x, f = moving_target(rng)  # unseen object motion and start pose
        for method in ("product", "gmr"):
            ref = tp.reference(frames=f, method=method)  # time-varying frames: one step per frame step
            assert isinstance(ref, Reference) and ref.mu.shape == (T, 2)
            assert _rel_err(ref.mu, x[:, 1:]).max() < 0.05
    # a GMM on the world data, blind to the frames, cannot do it
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        g = GMM(6, init="kbins", max_iter=100).fit(demos)
    assert _rel_err(g.reference(T=T).mu, x[:, 1:]).max() > 0.15


def test_handover_between_two_frames():
    tp, demos, _ = _fit(handover, M=8, K=6)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        g = GMM(6, init="kbins", max_iter=100).fit(demos)
    rng = np.random.default_rng(5)
    for _ in range(5):
        x, f = handover(rng)
        truth = x[:, 1:]
        rms = {m: np.sqrt((_rel_err(tp.reference(T, frames=f, method=m).mu, truth) ** 2).mean()) for m in ("product", "gmr")}
        base = np.sqrt((_rel_err(g.reference(T=T).mu, truth) ** 2).mean())
        assert rms["product"] < 0.05 and rms["gmr"] < 0.05
        assert base > 2.5 * max(rms.values())
        # both ends are held by one frame each: exact there
        ref = tp.reference(T, frames=f)
        assert _rel_err(ref.mu[[0, -1]], truth[[0, -1]]).max() < 0.01


def test_world_gmm_is_product_of_transformed_frame_gaussians():
    tp, _, frames = _fit(handover, M=4, K=3)
    f = frames[0]
    world = tp.world(f)
    assert isinstance(world, GMM)
    cov = tp.full_covariances_
    for k in range(3):
        Q = [np.linalg.inv(f.A[j] @ cov[k, j] @ f.A[j].T) for j in range(2)]
        mu = [f.A[j] @ tp.means_[k, j] + f.b[j] for j in range(2)]
        C = np.linalg.inv(Q[0] + Q[1])
        np.testing.assert_allclose(world.covariances_[k], C, rtol=1e-9, atol=1e-14)
        np.testing.assert_allclose(world.means_[k], C @ (Q[0] @ mu[0] + Q[1] @ mu[1]), rtol=1e-9, atol=1e-12)
    mean, _ = world.regress(S, [0], [1, 2])
    np.testing.assert_allclose(tp.regress(S, frames=f)[0], mean, rtol=1e-12)
    # time-varying frames equal to the constant ones give the same mixture at every step
    fT = Frames(np.broadcast_to(f.A, (5,) + f.A.shape), np.broadcast_to(f.b, (5,) + f.b.shape))
    _, mT, cT = tp.world_params(fT)
    np.testing.assert_allclose(mT, np.broadcast_to(world.means_, mT.shape), rtol=1e-12)
    np.testing.assert_allclose(tp.world(fT, t=3).covariances_, world.covariances_, rtol=1e-12)


def test_reference_along_state_sequence():
    tp, _, frames = _fit(handover, M=4, K=3)
    states = np.repeat([0, 1, 2], [30, 40, 30])
    ref = tp.reference(frames=frames[1], states=states)
    world = tp.world(frames[1])
    np.testing.assert_array_equal(ref.states, states)
    np.testing.assert_allclose(ref.mu, world.means_[states])
    sub = tp.reference(frames=frames[1], states=states, out_dims=[1, 2])
    np.testing.assert_allclose(sub.cov, world.covariances_[states][:, 1:, 1:])


def test_product_of_frames_closed_form_single_frame():
    # one frame: the product is just the affine map of the Gaussian
    rng = np.random.default_rng(0)
    means = rng.normal(size=(2, 1, 3))
    B = rng.normal(size=(2, 3, 3))
    covs = (B @ np.swapaxes(B, 1, 2) + np.eye(3))[:, None]
    A = rng.normal(size=(1, 3, 3)) + 3 * np.eye(3)
    b = rng.normal(size=(1, 3))
    m, c = product_of_frames(means, covs, Frames(A, b))
    np.testing.assert_allclose(m, means[:, 0] @ A[0].T + b[0], rtol=1e-10)
    np.testing.assert_allclose(c, A[0] @ covs[:, 0] @ A[0].T, rtol=1e-9)
    mm, cc, _ = gaussian_product(m[:, None], np.linalg.inv(c)[:, None])
    np.testing.assert_allclose(mm, m, rtol=1e-10)


def test_frames_validation_names_frame_and_demo():
    A = np.stack([np.eye(3), np.diag([1.0, 1.0, 0.0])])
    with pytest.raises(InputError, match=r"frame 1 \('goal'\) of demo 4 is singular"):
        Frames(A, np.zeros((2, 3)), names=["start", "goal"], demo=4)
    At = np.broadcast_to(np.eye(3), (10, 2, 3, 3)).copy()
    At[7, 0] = 0.0
    with pytest.raises(InputError, match="frame 0 of demo 2 is singular at step 7"):
        Frames(At, np.zeros((10, 2, 3)), demo=2)
    with pytest.raises(InputError, match="b must have shape"):
        Frames(np.eye(3)[None], np.zeros((2, 3)))
    bad = np.zeros((1, 3))
    bad[0, 1] = np.nan
    with pytest.raises(InputError, match="not finite"):
        Frames(np.eye(3)[None], bad)


def test_fit_bad_input():
    rng = np.random.default_rng(0)
    x, f = handover(rng)
    with pytest.raises(InputError, match="2 demos but 1 Frames"):
        TPGMM(2).fit([x, x], [f])
    with pytest.raises(InputError, match="D=2 but its frames have D=3"):
        TPGMM(2).fit([x[:, 1:]], [f])
    xb = x.copy()
    xb[3, 2] = np.inf
    with pytest.raises(InputError, match="sequence 1.*sample 3"):
        TPGMM(2).fit([x, xb], [f, f])
    fm = Frames(np.broadcast_to(f.A, (50,) + f.A.shape), np.broadcast_to(f.b, (50,) + f.b.shape))
    with pytest.raises(InputError, match="100 samples but 50 steps"):
        TPGMM(2).fit([x], [fm])
    tp = TPGMM(2, max_iter=5).fit([x], [f])
    with pytest.raises(InputError, match="fitted with P=2"):
        tp.world(Frames(f.A[:1], f.b[:1]))
    with pytest.raises(InputError, match="mix"):
        A = f.A.copy()
        A[:, 1, 0] = 0.5
        tp.regress(S, frames=Frames(A, f.b), method="gmr")


def test_caller_arrays_unmodified_save_load_and_determinism(tmp_path):
    rng = np.random.default_rng(1)
    data = [handover(rng) for _ in range(3)]
    demos = [d for d, _ in data]
    frames = [f for _, f in data]
    copies = [d.copy() for d in demos]
    a = TPGMM(4, init="kmeans++", random_state=3, max_iter=30).fit(demos, frames)
    b = TPGMM(4, init="kmeans++", random_state=3, max_iter=30).fit(demos, frames)
    for d, c in zip(demos, copies):
        np.testing.assert_array_equal(d, c)
    np.testing.assert_array_equal(a.means_, b.means_)
    assert a.log_likelihood_history_ == b.log_likelihood_history_
    # EM is monotone (without reg: reg comparable to a component's variance, as on these
    # noise-free demos, may lower the log-likelihood slightly)
    h = np.array(TPGMM(4, init="kmeans++", random_state=3, max_iter=30, reg=0.0).fit(demos, frames).log_likelihood_history_)
    assert np.all(np.diff(h) >= -1e-9 * np.abs(h[:-1]))
    path = tmp_path / "tp.npz"
    a.save(path)
    c = TPGMM.load(path)
    assert repr(c) == repr(a) and "P=2" in repr(c)
    np.testing.assert_array_equal(c.reference(20, frames=frames[0]).mu, a.reference(20, frames=frames[0]).mu)
    assert c.score(demos, frames) == a.score(demos, frames)


@pytest.mark.parametrize("ct", ["diag", "spherical", "tied"])
def test_other_covariance_types(ct):
    rng = np.random.default_rng(2)
    data = [handover(rng) for _ in range(3)]
    tp = TPGMM(3, ct, max_iter=20, reg=0.0).fit([d for d, _ in data], [f for _, f in data])
    h = np.array(tp.log_likelihood_history_)
    assert np.all(np.diff(h) >= -1e-9 * np.abs(h[:-1]))
    assert tp.full_covariances_.shape == (3, 2, 3, 3)
    assert np.isfinite(tp.reference(10, frames=data[0][1]).mu).all()
