"""ProMP (eq. 25-31): fit, distributions, conditioning, sampling, reference, errors."""

import numpy as np
import pytest

import occtrl as oc
from occtrl.data import Demo
from occtrl.exceptions import InputError
from occtrl.models.promp import ProMP

SNAKE = oc.data.lasa("Snake")


@pytest.fixture(scope="module")
def promp():
    return ProMP(n_basis=20).fit(SNAKE[:5])


def test_weights_are_per_demo_ridge_regressions(promp):
    K = 20
    for m, d in enumerate(SNAKE[:5]):
        z = (d.t - d.t[0]) / d.duration
        Phi = promp.basis(z)
        W = np.linalg.solve(Phi.T @ Phi + 1e-8 * np.eye(K), Phi.T @ d.x)  # eq. (29)
        np.testing.assert_allclose(promp.weights_[m].reshape(K, 2), W, rtol=1e-8, atol=1e-8)
    flat = promp.weights_
    np.testing.assert_allclose(promp.mean_w, flat.mean(0))
    lam = np.linalg.eigvalsh(promp.cov_w)
    assert lam.min() >= 1e-6 - 1e-12 * lam.max()  # eq. (25) floor


def test_trajectory_distribution_eq31(promp):
    T = 50
    mu, S = promp.trajectory_distribution(T)
    m, C = promp.mean_cov(T)
    np.testing.assert_allclose(mu.reshape(T, 2), m, atol=1e-10)
    for t in (0, 17, 49):
        np.testing.assert_allclose(S[2 * t:2 * t + 2, 2 * t:2 * t + 2], C[t], atol=1e-9)
    m2, v = promp.mean_var(T)
    np.testing.assert_allclose(v, np.diagonal(C, axis1=1, axis2=2), atol=1e-10)
    # the mean follows the demos' mean
    demo_mean = np.mean([d.resample(T).x for d in SNAKE[:5]], axis=0)
    assert np.abs(m - demo_mean).max() < 0.5


def test_demos_of_different_lengths():
    demos = [SNAKE[0], SNAKE[1].resample(400), SNAKE[2].resample(731)]
    p = ProMP(15).fit(demos)
    ref = ProMP(15).fit([d.resample(1000) for d in demos])
    assert np.abs(p.mean(200) - ref.mean(200)).max() < 0.05
    # bare arrays of different lengths are read on the phase [0, 1] as well
    bare = ProMP(15).fit([d.x for d in demos])
    np.testing.assert_allclose(bare.mean(200), p.mean(200), atol=1e-9)


def _information_form(p, H, y, Sy):
    P0 = np.linalg.inv(p.cov_w)
    Pn = P0 + H.T @ np.linalg.solve(Sy, H)
    C = np.linalg.inv(Pn)
    return C @ (P0 @ p.mean_w + H.T @ np.linalg.solve(Sy, y)), C


def test_conditioning_equals_information_form():
    promp = ProMP(n_basis=20, min_eigenvalue=1e-2).fit(SNAKE[:5])  # well conditioned inverse for the reference
    xv = np.array([20.0, 10.0])
    c = promp.condition(0.5, xv, 1e-2 * np.eye(2))
    H = np.kron(promp.basis(np.array([0.5])), np.eye(2))
    mu, C = _information_form(promp, H, xv, 1e-2 * np.eye(2))
    np.testing.assert_allclose(c.mean_w, mu, atol=1e-6)
    np.testing.assert_allclose(c.cov_w, C, atol=1e-6)


def test_passes_through_every_via_point_within_3_std():
    # the eigenvalue floor (eq. 25) is the room the prior leaves outside the demos' span:
    # 0.1 mm^2 lets via-points of a held-out demo be reached
    promp = ProMP(n_basis=20, min_eigenvalue=0.1).fit(SNAKE[:5])
    held_out = SNAKE[6]
    z = np.array([0.0, 0.3, 0.55, 1.0])
    X = held_out.x[np.round(z * (held_out.T - 1)).astype(int)]
    covs = np.stack([np.diag([1e-2, 4e-2]), 1e-4 * np.eye(2), np.array([[1e-2, 5e-3], [5e-3, 1e-2]]), 1e-3 * np.eye(2)])
    c = promp.condition(z, X, covs)
    mean, cov = c.mean_cov(z, noise=False)
    for j in range(4):
        r = mean[j] - X[j]
        assert np.sqrt(r @ np.linalg.solve(covs[j], r)) < 3.0
        # and its own spread there is no larger than the via-point's
        assert np.linalg.eigvalsh(covs[j] - cov[j]).min() > -1e-9
    # samples of the conditioned ProMP go through the via-point too
    S = c.sample(200, z, random_state=0)
    assert np.abs(S[:, 1] - X[1]).max() < 3 * np.sqrt(1e-4) * 3


def test_several_at_once_equals_one_after_another(promp):
    a = promp.condition([0.2, 0.7], np.array([[30.0, 5.0], [5.0, 0.0]]), 1e-3 * np.eye(2))
    b = promp.condition(0.2, [30.0, 5.0], 1e-3 * np.eye(2)).condition(0.7, [5.0, 0.0], 1e-3 * np.eye(2))
    np.testing.assert_allclose(a.mean_w, b.mean_w, atol=1e-6)
    np.testing.assert_allclose(a.cov_w, b.cov_w, atol=1e-6)


def test_velocity_via_point(promp):
    dx = np.array([-5.0, 3.0])  # mm/s at mid-movement
    c = promp.condition(0.5, dx=dx, dx_cov=1e-4 * np.eye(2))
    T = 2001
    m = c.mean(T)
    vel = np.gradient(m, c.duration_ / (T - 1), axis=0)
    np.testing.assert_allclose(vel[1000], dx, atol=0.05)


def test_infinitely_wide_via_point_returns_the_prior(promp):
    with np.errstate(invalid="ignore"):
        wide = np.inf * np.eye(2)  # inf on the diagonal, inf * 0 = NaN off it
    c = promp.condition(0.5, [1e3, -1e3], wide)
    np.testing.assert_array_equal(c.mean_w, promp.mean_w)
    np.testing.assert_array_equal(c.cov_w, promp.cov_w)
    c2 = promp.condition(0.5, [1e3, -1e3], 1e14 * np.eye(2))
    np.testing.assert_allclose(c2.mean_w, promp.mean_w, atol=1e-6)
    # one free coordinate: only the other one constrains
    half = promp.condition(0.5, [20.0, 1e3], np.diag([1e-4, np.inf]))
    ref = promp.condition(0.5, [20.0, 0.0], np.diag([1e-4, 1e16]))
    np.testing.assert_allclose(half.mean_w, ref.mean_w, atol=1e-6)


def test_sampling_statistics(promp):
    S = promp.sample(4000, 30, random_state=1)
    m, v = promp.mean_var(30, noise=False)
    np.testing.assert_allclose(S.mean(0), m, atol=4 * np.sqrt(v.max() / 4000))
    np.testing.assert_allclose(S.var(0), v, rtol=0.15, atol=1e-4)


def test_reference_positions_and_velocities(promp):
    ref = promp.reference(100)
    m, C = promp.mean_cov(100)
    np.testing.assert_allclose(ref.mu, m)
    np.testing.assert_allclose(ref.Q[40], np.linalg.inv(C[40] + 1e-6 * np.eye(2)), rtol=1e-6)
    r2 = promp.reference(100, order=2)
    assert r2.mu.shape == (100, 4) and r2.Q.shape == (100, 4, 4)
    fd = np.gradient(r2.mu[:, :2], r2.dt, axis=0)
    assert np.abs(fd[2:-2] - r2.mu[2:-2, 2:]).max() < 0.05 * np.abs(r2.mu[:, 2:]).max()


def test_no_user_array_modified():
    # movement_primitives' ProMP.imitate normalizes the caller's time array in place
    ts = [d.t.copy() for d in SNAKE[:3]]
    xs = [d.x.copy() for d in SNAKE[:3]]
    ProMP(10).fit(list(zip(ts, xs)))
    for t, x, d in zip(ts, xs, SNAKE[:3]):
        np.testing.assert_array_equal(t, d.t)
        np.testing.assert_array_equal(x, d.x)
    p = ProMP(10).fit(SNAKE[:3])
    xv, cv = np.array([1.0, 2.0]), 1e-3 * np.eye(2)
    p.condition(0.4, xv, cv)
    np.testing.assert_array_equal(xv, [1.0, 2.0])
    np.testing.assert_array_equal(cv, 1e-3 * np.eye(2))


def test_time_arrays_read_only_and_phase_invariant():
    """The phase is computed from a copy of each demo's time stamps: read-only (M, T) time
    arrays in any units and with any offset give the same weights as the same demos on
    [0, 1] (the peer normalizes the caller's array in place instead)."""
    Ts = np.array([d.t for d in SNAKE[:3]])
    Xs = np.array([d.x for d in SNAKE[:3]])
    Ts.setflags(write=False)
    before = Ts.copy()
    a = ProMP(10).fit(list(zip(Ts, Xs)))
    np.testing.assert_array_equal(Ts, before)
    unit = (Ts - Ts[:, :1]) / (Ts[:, -1:] - Ts[:, :1])
    b = ProMP(10).fit(list(zip(5.0 + 1e3 * unit, Xs)))  # in ms, starting at 5 ms
    np.testing.assert_allclose(a.weights_, b.weights_, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(b.duration_, 1e3, rtol=1e-12)


def test_bad_input(promp):
    with pytest.raises(InputError, match="outside"):
        promp.condition(1.2, [0.0, 0.0])
    with pytest.raises(InputError, match="outside"):
        promp.condition([0.5, -0.1], np.zeros((2, 2)))
    with pytest.raises(InputError):
        promp.condition(0.5, [0.0, np.nan])
    with pytest.raises(InputError):
        promp.condition(0.5)
    short = Demo(np.linspace(0, 1, 8), np.zeros((8, 2)))
    with pytest.raises(InputError, match="8 samples for 20 weights"):
        ProMP(20, ridge=0.0).fit([short, short])
    ProMP(20, ridge=1e-6).fit([short, short])
    bad = SNAKE[0].x.copy()
    bad[5] = np.nan
    with pytest.raises(InputError, match="sample 5"):
        ProMP().fit([(SNAKE[0].t, bad)])


def test_save_load(tmp_path, promp):
    promp.save(tmp_path / "p.npz")
    p = ProMP.load(tmp_path / "p.npz")
    np.testing.assert_allclose(p.mean(50), promp.mean(50))
    np.testing.assert_allclose(p.condition(0.5, [20.0, 10.0], 1e-4 * np.eye(2)).mean_w,
                               promp.condition(0.5, [20.0, 10.0], 1e-4 * np.eye(2)).mean_w)


@pytest.mark.parametrize(
    "bad, match",
    [
        ("abc", "got a string"),
        (["abc", "def"], "demo 0: expected an array .* got a string"),
        ([np.array([["a", "b"]] * 10)], "demo 0: cannot be read as a numeric array"),
        ([[[1.0, 2.0], [3.0]]], "demo 0: cannot be read as a numeric array"),
        ([(np.linspace(0, 1, 3), [[1.0, 2.0], [3.0], [4.0, 5.0]])], "demo 0 x: cannot be read as a numeric array"),
        (None, "expected demonstrations"),
    ],
)
def test_strings_and_ragged_demos_rejected_clearly(bad, match):
    with pytest.raises(InputError, match=match):
        ProMP(5).fit(bad)


def test_settings_validated():
    for kwargs, match in [({"n_basis": 2.5}, "n_basis must be an integer >= 2"), ({"n_basis": None}, "n_basis"),
                          ({"ridge": -1.0}, "ridge"), ({"noise": np.nan}, "noise"), ({"overlap": 1.0}, "overlap")]:  # fmt: skip
        with pytest.raises(InputError, match=match):
            ProMP(**kwargs)


def test_scale_equivariant_and_out_of_range_rejected():
    """ProMP is linear in the data: fitted on a x + b it gives a mu_w + b and a^2 Sigma_w
    (with the eigenvalue floor and the noise in the same squared units)."""
    demos = [(d.t, d.x) for d in SNAKE[:4]]
    a, b = 2.0**30, 1e9
    ref = ProMP(10, min_eigenvalue=1e-6).fit(demos)
    big = ProMP(10, min_eigenvalue=1e-6 * a**2).fit([(t, a * x + b) for t, x in demos])
    np.testing.assert_allclose((big.mean_w - b) / a, ref.mean_w, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(big.cov_w / a**2, ref.cov_w, rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(big.reference(50).Q * a**2, ref.reference(50).Q, rtol=1e-5)
    with pytest.raises(InputError, match="spread over .* rescale"):
        ProMP(10).fit([(t, 1e160 * x) for t, x in demos])
    with pytest.raises(InputError, match="n must be an integer"):
        ref.sample(2.5)
    with pytest.raises(InputError, match="T must be an integer >= 2"):
        ref.reference(1)


def test_positions_and_velocities_at_several_phases_at_once(promp):
    # x and dx at two phases in one conditioning = x first, then dx (Gaussian conditioning is
    # order-free), whatever the row layout
    X, dX = np.array([[30.0, 5.0], [5.0, 0.0]]), np.array([[-5.0, 3.0], [1.0, -2.0]])
    a = promp.condition([0.2, 0.7], X, 1e-3 * np.eye(2), dx=dX, dx_cov=1e-2 * np.eye(2))
    b = promp.condition([0.2, 0.7], X, 1e-3 * np.eye(2)).condition([0.2, 0.7], dx=dX, dx_cov=1e-2 * np.eye(2))
    np.testing.assert_allclose(a.mean_w, b.mean_w, atol=1e-6)
    np.testing.assert_allclose(a.cov_w, b.cov_w, atol=1e-6)


def test_covariance_forms_and_the_exact_default(promp):
    xv = [20.0, 3.0]
    base = promp.condition(0.4, xv, 1e-2 * np.eye(2))
    for same in (promp.condition(0.4, xv, 1e-2), promp.condition(0.4, xv, 1e-2 * np.eye(2)[None])):  # scalar, (P, D, D)
        np.testing.assert_allclose(same.mean_w, base.mean_w, rtol=1e-12)
        np.testing.assert_allclose(same.cov_w, base.cov_w, rtol=1e-12, atol=1e-12)
    exact = promp.condition(0.4, xv)  # no covariance: exact (1e-12)
    ref = promp.condition(0.4, xv, 1e-12 * np.eye(2))
    np.testing.assert_allclose(exact.mean_w, ref.mean_w, rtol=1e-12)
    assert exact.noise == promp.noise and exact.n_basis == promp.n_basis
    assert f"{promp.n_basis * promp.D_} weights" in repr(promp)
    r = promp.reference(50)
    np.testing.assert_allclose(r.dt, promp.duration_ / 49, rtol=1e-14)


def test_bad_input_names_the_argument(promp):
    for kwargs, name in [(dict(x=[0.0, 0.0, 0.0]), "x"), (dict(x=[0.0, 0.0], cov=np.eye(3)), "cov"), (dict(dx=[0.0]), "dx"),
                         (dict(dx=[0.0, 0.0], dx_cov="abc"), "dx_cov"), (dict(x="abc"), "x")]:
        with pytest.raises(InputError, match=f"^{name}"):
            promp.condition(0.5, **kwargs)
    with pytest.raises(InputError, match="^phase"):
        promp.condition(np.nan, [0.0, 0.0])
    with pytest.raises(InputError, match="^phase"):
        promp.condition("abc", [0.0, 0.0])


def test_defaults_settings_and_their_checks():
    p = ProMP()
    assert p.n_basis == 20 and p.min_eigenvalue == 1e-6 and p.noise is None
    from occtrl.models.basis import RadialBasis

    z = np.linspace(0, 1, 7)
    np.testing.assert_allclose(ProMP(overlap=0.3).basis(z), RadialBasis.cover(20, 0.0, 1.0, 0.3, normalized=True)(z), rtol=1e-14)
    for bad in (0.0, 1.0, 1.5):
        with pytest.raises(InputError, match="^overlap"):
            ProMP(overlap=bad)
    for kwargs in (dict(ridge="a"), dict(min_eigenvalue=-1.0), dict(noise=-1.0), dict(overlap="a")):
        name = next(iter(kwargs))
        with pytest.raises(InputError, match=f"^{name} must"):
            ProMP(**kwargs)
    for kwargs in (dict(min_eigenvalue=-1.0), dict(noise=-1.0)):
        with pytest.raises(InputError, match=r"\(squared units of x\)"):
            ProMP(**kwargs)


def test_noise_phases_and_single_demo():
    # demos starting at t = 5 s with non-uniform samples: phases are (t - t0) / duration;
    # the noise is the mean squared residual of the per-demo ridge fits (eq. 29)
    rng = np.random.default_rng(3)
    demos = []
    for _ in range(3):
        t = 5.0 + np.sort(np.r_[0.0, rng.uniform(0, 2.0, 58), 2.0])
        demos.append(Demo(t, np.c_[np.sin(t), np.cos(2 * t)] + 0.01 * rng.standard_normal((60, 2))))
    p = ProMP(n_basis=10, ridge=1e-6).fit(demos)
    sse, n = 0.0, 0
    for m, d in enumerate(demos):
        Phi = p.basis((d.t - d.t[0]) / d.duration)
        W = np.linalg.solve(Phi.T @ Phi + 1e-6 * np.eye(10), Phi.T @ d.x)
        np.testing.assert_allclose(p.weights_[m].reshape(10, 2), W, rtol=1e-7, atol=1e-9)
        sse, n = sse + ((d.x - Phi @ W) ** 2).sum(), n + d.x.size
    np.testing.assert_allclose(p.noise_, sse / n, rtol=1e-8)
    assert p.T_ == 60
    assert ProMP(n_basis=10, noise=0.25).fit(demos).noise_ == 0.25
    one = ProMP(n_basis=10, ridge=1e-6).fit(demos[:1])  # one demo: no spread, the floor alone
    np.testing.assert_allclose(np.linalg.eigvalsh(one.cov_w), 1e-6, rtol=1e-9)


def test_reference_time_step_regularization_and_defaults(promp):
    # an explicit dt sets the duration dt (T - 1): the velocity rows are the derivative of the
    # position mean over that duration (finite differences); reg is added before inversion
    T, dt = 400, 0.01
    r = promp.reference(T, dt=dt, order=2)
    assert r.dt == dt
    pos, vel = r.mu[:, :2], r.mu[:, 2:]
    np.testing.assert_allclose(vel[1:-1], (pos[2:] - pos[:-2]) / (2 * dt), rtol=1e-3, atol=1e-3 * np.abs(vel).max())
    mu, cov = promp.mean_cov(50)
    r1 = promp.reference(50, reg=1.0)
    np.testing.assert_allclose(r1.Q[10], np.linalg.inv(cov[10] + np.eye(2)), rtol=1e-9)
    r2 = promp.reference(50, order=2, reg=1.0)
    np.testing.assert_allclose(np.linalg.inv(r2.Q[10])[:2, :2], cov[10] + np.eye(2), rtol=1e-8)
    assert promp.reference().T == promp.T_
    with pytest.raises(InputError, match=r"^dt must be finite and > 0 \(s\)"):
        promp.reference(50, dt=0.0)
    with pytest.raises(InputError, match=r"^T \(phase steps\) must"):
        promp.mean(0)
    assert promp.mean(0.5).shape == (1, 2)


def test_sample_defaults_seed_and_noise(promp):
    assert promp.sample().shape == (1, promp.T_, 2)
    np.testing.assert_array_equal(promp.sample(2, phase=30, random_state=4), promp.sample(2, phase=30, random_state=4))
    clean = promp.sample(3, phase=30, random_state=4)
    noisy = promp.sample(3, phase=30, random_state=4, noise=True)
    assert noisy.shape == clean.shape and np.isfinite(noisy).all()
    d = noisy - clean  # the same weights, then N(0, noise) per sample
    assert 0.5 * promp.noise_ < d.var() < 2.0 * promp.noise_
