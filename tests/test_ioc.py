import numpy as np
import pytest

from occtrl.control import Integrator, Reference, lqt
from occtrl.control.ioc import IOCResult, demo_controls, ioc_bilevel, ioc_kkt, ioc_variability, kkt_residual
from occtrl.exceptions import InputError

SYSTEM = Integrator(dim=2, order=2, dt=0.05)
T = 40
SEG = np.repeat([0, 1], T // 2)
Q_TRUE = np.stack([np.diag([10.0, 1.0, 0.5, 0.1]), np.diag([1.0, 20.0, 0.2, 0.3])])
MU_SEG = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
R_TRUE = 0.01


def make_demos(Q_seg=Q_TRUE, R=R_TRUE, M=6, seed=0):
    ref = Reference(MU_SEG[SEG], Q_seg[SEG], states=SEG)
    rng = np.random.default_rng(seed)
    X = np.stack([lqt(SYSTEM, ref, R=R, x0=rng.normal(size=4)).x for _ in range(M)])
    return ref, X


def q_error(res, Q_seg=Q_TRUE, R=R_TRUE):
    """Relative Frobenius error per segment, comparing at the scale trace(R) = m."""
    R = R * np.eye(2) if np.ndim(R) == 0 else R
    truth = Q_seg * 2 / np.trace(R)
    return np.array([np.linalg.norm(res.Q[s] - truth[s]) / np.linalg.norm(truth[s]) for s in range(len(truth))])


def test_kkt_recovers_diagonal_weights_noiseless():
    ref, X = make_demos()
    res = ioc_kkt(SYSTEM, X, mu=ref)  # segments taken from ref.states
    assert isinstance(res, IOCResult) and res.method == "kkt"
    assert q_error(res).max() < 0.05 and q_error(res).max() < 1e-8  # 5% asked; exact in fact
    np.testing.assert_allclose(res.relative_error(Q_TRUE, R_TRUE), q_error(res), atol=1e-12)
    np.testing.assert_allclose(res.R, np.eye(2), atol=1e-12)
    assert res.residual < 1e-8 and res.kkt_residual < 1e-8
    # the recovered cost reproduces the demonstrations
    sol = lqt(SYSTEM, res.reference(), R=res.R, x0=X[2, 0])
    np.testing.assert_allclose(sol.x, X[2], atol=1e-8)


def test_kkt_estimates_targets_too():
    ref, X = make_demos()
    res = ioc_kkt(SYSTEM, X, mu=None, segments=SEG)
    assert q_error(res).max() < 1e-6
    np.testing.assert_allclose(res.mu, MU_SEG[SEG], atol=1e-6)


def test_kkt_full_weights_with_coupling():
    rng = np.random.default_rng(1)
    L = rng.normal(size=(2, 4, 4))
    Q_full = L @ np.swapaxes(L, 1, 2) + 0.1 * np.eye(4)
    R_full = np.array([[0.02, 0.005], [0.005, 0.01]])
    ref, X = make_demos(Q_full, R_full, M=8)
    res = ioc_kkt(SYSTEM, X, mu=ref, Q_form="full", R_form="full")
    assert q_error(res, Q_full, R_full).max() < 1e-6
    np.testing.assert_allclose(res.R, R_full * 2 / np.trace(R_full), atol=1e-8)
    assert not res.info["projected"]


def test_kkt_degrades_gracefully_with_noise():
    ref, X = make_demos()
    noise = np.random.default_rng(2).normal(size=X.shape)
    errs, resid = [], []
    for sigma in (1e-7, 1e-5, 1e-3):
        res = ioc_kkt(SYSTEM, X + sigma * noise, mu=ref)
        errs.append(q_error(res).max())
        resid.append(res.residual)
        assert np.all(np.linalg.eigvalsh(res.Q) >= 0) and np.all(np.linalg.eigvalsh(res.R) > 0)
    # the error grows at most linearly with the noise level (about 17 sigma here)
    assert all(e < 50 * s for e, s in zip(errs, (1e-7, 1e-5, 1e-3)))
    assert errs[0] < errs[1] < errs[2] and resid[0] < resid[1] < resid[2]


def test_bilevel_recovers_weights():
    ref, X = make_demos(M=4)
    res = ioc_bilevel(SYSTEM, X, mu=ref, R=0.5)  # any R: the result is reported at trace(R) = m
    assert res.method == "bilevel" and res.info["status"] == "Solve_Succeeded"
    assert q_error(res).max() < 0.05
    assert res.residual < 1e-6 and res.kkt_residual < 1e-4
    # noisy demos (starts kept): the output-error fit beats the KKT residual (5e-4 vs 2e-2 here)
    noisy = X + 1e-3 * np.random.default_rng(3).normal(size=X.shape)
    noisy[:, 0] = X[:, 0]
    kkt = ioc_kkt(SYSTEM, noisy, mu=ref)
    res_n = ioc_bilevel(SYSTEM, noisy, mu=ref, init=kkt)
    assert q_error(res_n).max() < 0.01 and q_error(res_n).max() < 0.2 * q_error(kkt).max()
    # the condensed form (differentiating through the dense eq. 50 solve) finds the same optimum
    res_c = ioc_bilevel(SYSTEM, noisy, mu=ref, init=kkt, formulation="condensed")
    assert res_c.info["formulation"] == "condensed"
    np.testing.assert_allclose(res_c.Q, res_n.Q, rtol=1e-5, atol=1e-8 * np.abs(res_n.Q).max())
    assert abs(res_n.residual - 1e-3) < 3e-4  # the fit stops at the noise level


def test_bilevel_full_form():
    ref, X = make_demos(M=4)
    one = np.zeros(T, dtype=int)
    # a single full precision for the whole horizon, data generated with it
    Q1 = np.array([[5.0, 1.0, 0.0, 0.0], [1.0, 3.0, 0.0, 0.2], [0.0, 0.0, 0.5, 0.0], [0.0, 0.2, 0.0, 0.4]])
    ref1 = Reference(MU_SEG[SEG], np.broadcast_to(Q1, (T, 4, 4)))
    rng = np.random.default_rng(4)
    X1 = np.stack([lqt(SYSTEM, ref1, R=R_TRUE, x0=rng.normal(size=4)).x for _ in range(4)])
    res = ioc_bilevel(SYSTEM, X1, mu=ref1, segments=one, Q_form="full", R=R_TRUE)
    assert np.linalg.norm(res.Q[0] - Q1 / R_TRUE) / np.linalg.norm(Q1 / R_TRUE) < 0.05


def test_variability_is_inverse_covariance():
    rng = np.random.default_rng(5)
    Tn, M = 10, 3000
    covs = np.stack([np.array([[1.0, 0.3], [0.3, 0.5]]), np.array([[0.1, 0.0], [0.0, 2.0]])])
    seg = np.repeat([0, 1], Tn // 2)
    mu = rng.normal(size=(Tn, 2))
    X = mu + np.einsum("tij,mtj->mti", np.linalg.cholesky(covs[seg]), rng.normal(size=(M, Tn, 2)))
    res = ioc_variability(X, segments=seg, reg=0.0)
    for s in range(2):
        err = np.linalg.norm(res.Q[s] - np.linalg.inv(covs[s])) / np.linalg.norm(np.linalg.inv(covs[s]))
        assert err < 0.05
    # per step: exactly the inverse of numpy's sample covariance
    per = ioc_variability(X[:50], per_step=True, reg=0.0)
    for t in (0, 7):
        np.testing.assert_allclose(per.Q[t], np.linalg.inv(np.cov(X[:50, t].T)), rtol=1e-8)
    assert per.reference().T == Tn


def test_variability_with_system_reports_kkt_residual():
    ref, X = make_demos()
    res = ioc_variability(X, segments=SEG, system=SYSTEM, R=1.0)
    assert np.isfinite(res.kkt_residual) and res.R.shape == (2, 2)
    # the true weights satisfy the optimality conditions, the variability estimate does not
    assert kkt_residual(SYSTEM, X, ref.Q, ref.mu, R_TRUE * np.eye(2)) < 1e-8 < res.kkt_residual


def test_demo_controls_are_exact():
    ref, X = make_demos(M=2)
    U, dyn = demo_controls(SYSTEM, X)
    np.testing.assert_allclose(U[0], lqt(SYSTEM, ref, R=R_TRUE, x0=X[0, 0]).u, atol=1e-9)
    assert dyn < 1e-12


def test_ioc_inputs_not_modified():
    ref, X = make_demos(M=3)
    Xc = X.copy()
    ioc_kkt(SYSTEM, X, mu=ref)
    ioc_variability(X)
    np.testing.assert_array_equal(X, Xc)


def test_ioc_bad_inputs():
    ref, X = make_demos(M=3)
    with pytest.raises(InputError, match="same shape"):
        ioc_kkt(SYSTEM, [X[0], X[1][:-1]], mu=ref)
    bad = X.copy()
    bad[1, 7, 2] = np.nan
    with pytest.raises(InputError, match="demo 1.*sample 7"):
        ioc_kkt(SYSTEM, bad, mu=ref)
    with pytest.raises(InputError, match="state dimension"):
        ioc_kkt(SYSTEM, X[:, :, :2], mu=ref)
    with pytest.raises(InputError, match="segments"):
        ioc_kkt(SYSTEM, X, mu=ref.mu, segments=np.zeros(T + 1, dtype=int))
    with pytest.raises(InputError, match="gaps"):
        ioc_kkt(SYSTEM, X, mu=ref.mu, segments=np.repeat([0, 2], T // 2))
    with pytest.raises(InputError, match="form"):
        ioc_kkt(SYSTEM, X, mu=ref, Q_form="banded")
    with pytest.raises(InputError, match="mu"):
        ioc_bilevel(SYSTEM, X, mu=None)
    with pytest.raises(InputError, match="formulation"):
        ioc_bilevel(SYSTEM, X, mu=ref, formulation="shooting")
    with pytest.raises(InputError, match="2 demonstrations"):
        ioc_variability(X[:1])
    for fn in (lambda Z: ioc_kkt(SYSTEM, Z, mu=ref), lambda Z: ioc_bilevel(SYSTEM, Z, mu=ref), lambda Z: ioc_variability(Z)):
        with pytest.raises(InputError, match="no demonstration given"):
            fn(X[:0])  # zero demos: an error, not a Reference


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_bilevel_converges_on_noisy_demos_from_a_poor_kkt_start(seed):
    """At 1 % state noise the KKT estimate collapses towards zero weights (error ~1); from
    it the bilevel fit used to drift to weights 1e5 x too large (IPOPT's barrier towards the
    middle of [1e-10, 1e10]). It must reach the optimum: a mismatch no larger than that of
    the true weights, and weights close to them (the problem of problems/ioc_experiment.py)."""
    from occtrl.control.ioc_bilevel import _rollout_mismatch

    seg = np.repeat([0, 1, 2], 20)
    Q3 = np.array([np.diag([1.0, 0.2, 0.05, 0.05]), np.diag([20.0, 50.0, 0.5, 0.2]), np.diag([100.0, 100.0, 5.0, 5.0])])
    mu = np.array([[0.0, 0.0, 0.0, 0.0], [0.6, 0.8, 0.0, 0.0], [1.0, 0.2, 0.0, 0.0]])[seg]
    ref = Reference(mu, Q3[seg], states=seg)
    rng = np.random.default_rng(seed)  # the draws of ioc_experiment, up to its noise level 0.01
    starts = [np.concatenate([rng.normal(scale=0.3, size=2), rng.normal(scale=0.5, size=2)]) for _ in range(8)]
    clean = np.stack([lqt(SYSTEM, ref, R=R_TRUE, x0=x0).x for x0 in starts])
    for noise in (0.0, 0.002, 0.01):
        X = clean + noise * np.ptp(clean[:, :, :2]) * rng.standard_normal(clean.shape)
    kkt = ioc_kkt(SYSTEM, X, mu=ref)
    assert q_error(kkt, Q3).max() > 0.5  # the poor start
    res = ioc_bilevel(SYSTEM, X, mu=ref, init=kkt, max_iter=300)
    assert res.info["status"] == "Solve_Succeeded"
    assert res.residual <= _rollout_mismatch(SYSTEM, X, mu, seg, Q3, R_TRUE * np.eye(2)) * (1 + 1e-6)
    assert q_error(res, Q3).max() < 0.1


def test_bilevel_keeps_an_exact_start():
    ref, X = make_demos(M=4)
    kkt = ioc_kkt(SYSTEM, X, mu=ref)  # exact on noiseless demos
    res = ioc_bilevel(SYSTEM, X, mu=ref, init=kkt)
    assert res.info["status"] in ("Solve_Succeeded", "Start_Fits_Exactly")
    assert q_error(res).max() < 1e-6 and res.residual < 1e-9


def test_kkt_with_free_steps_via_points():
    # via-point cost: precisions only at steps 15 (segment 0) and 39 (segment 1), free elsewhere
    seg = np.full(T, -1)
    seg[15], seg[39] = 0, 1
    Qv = np.stack([np.diag([3.0, 1.0, 0.0, 0.0]), np.diag([1.0, 2.0, 0.5, 0.5])])
    Qt = np.zeros((T, 4, 4))
    Qt[15], Qt[39] = Qv
    mu = np.zeros((T, 4))
    mu[15, :2], mu[39, :2] = [1.0, -1.0], [2.0, 0.5]
    ref = Reference(mu, Qt, states=seg)
    rng = np.random.default_rng(6)
    X = np.stack([lqt(SYSTEM, ref, R=1e-3, x0=rng.normal(size=4)).x for _ in range(6)])
    res = ioc_kkt(SYSTEM, X, mu=ref)
    assert res.relative_error(Qv, 1e-3).max() < 1e-6
    np.testing.assert_array_equal(res.Q_t[:15], 0.0)


def test_kkt_bounds_active_with_zero_weights():
    # free velocities (true weight 0) and noise: the unconstrained fit goes negative, the
    # bounded least squares (a QP) keeps Q >= 0 and stays close
    Qz = np.stack([np.diag([10.0, 1.0, 0.0, 0.0]), np.diag([1.0, 20.0, 0.0, 0.0])])
    ref, X = make_demos(Qz)
    noisy = X + 1e-5 * np.random.default_rng(2).normal(size=X.shape)
    res = ioc_kkt(SYSTEM, noisy, mu=ref)
    assert res.info["status"] == "qp"
    assert np.all(np.diagonal(res.Q, axis1=1, axis2=2) >= 0)
    assert q_error(res, Qz).max() < 1e-3


def test_bilevel_weights_stay_in_their_box():
    """IPOPT relaxes bounds (bound_relax_factor 1e-8): at T = 12 in ioc_experiment a weight
    at its lower bound came back negative and the result was an indefinite Reference."""
    seg = np.repeat([0, 1, 2], 4)
    Q3 = np.array([np.diag([1.0, 0.2, 0.05, 0.05]), np.diag([20.0, 50.0, 0.5, 0.2]), np.diag([100.0, 100.0, 5.0, 5.0])])
    mu = np.array([[0.0, 0.0, 0.0, 0.0], [0.6, 0.8, 0.0, 0.0], [1.0, 0.2, 0.0, 0.0]])[seg]
    ref = Reference(mu, Q3[seg], states=seg)
    rng = np.random.default_rng(0)  # the draws of ioc_experiment -o T=12, up to its noise level 0.01
    starts = [np.concatenate([rng.normal(scale=0.3, size=2), rng.normal(scale=0.5, size=2)]) for _ in range(8)]
    clean = np.stack([lqt(SYSTEM, ref, R=R_TRUE, x0=x0).x for x0 in starts])
    for noise in (0.0, 0.002, 0.01):
        X = clean + noise * np.ptp(clean[:, :, :2]) * rng.standard_normal(clean.shape)
    res = ioc_bilevel(SYSTEM, X, mu=ref, init=ioc_kkt(SYSTEM, X, mu=ref), max_iter=300)
    assert np.all(np.linalg.eigvalsh(res.Q) > 0)
    res.reference()  # a valid Reference


def test_demos_that_are_not_arrays_are_named():
    # issue 15 (catalogue): X=None or a scalar gave "'NoneType' object is not iterable"
    for X in (None, 1.0, "abc"):
        with pytest.raises(InputError, match="demos"):
            ioc_variability(X)


def test_bilevel_max_iter_is_checked_without_int():
    # issue 15 (catalogue): max_iter=None / inf reached int(), -1 an IPOPT option error
    system = Integrator(2, order=2, dt=0.05)
    X = np.zeros((2, 10, 4))
    for max_iter in (None, "abc", float("inf"), -1, 2.5):
        with pytest.raises(InputError, match="max_iter"):
            ioc_bilevel(system, X, X[0], max_iter=max_iter)
