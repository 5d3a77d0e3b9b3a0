import numpy as np
import pytest

from occtrl import Reference
from occtrl.exceptions import DataFileError, InputError
from occtrl.reference import covariance_to_precision


def random_spd(rng, T, n):
    A = rng.normal(size=(T, n, n))
    return A @ np.swapaxes(A, 1, 2) + 0.1 * np.eye(n)


def test_from_covariances_inverts():
    rng = np.random.default_rng(0)
    S = random_spd(rng, 5, 3)
    ref = Reference.from_covariances(rng.normal(size=(5, 3)), S, reg=0.0)
    np.testing.assert_allclose(ref.Q @ S, np.broadcast_to(np.eye(3), (5, 3, 3)), atol=1e-10)
    np.testing.assert_array_equal(ref.Q, np.swapaxes(ref.Q, 1, 2))
    assert ref.T == 5 and ref.n == 3


def test_select_is_marginal_precision():
    rng = np.random.default_rng(1)
    S = random_spd(rng, 4, 4)
    ref = Reference.from_covariances(rng.normal(size=(4, 4)), S, reg=0.0)
    sub = ref.select([0, 2])
    expected = np.linalg.inv(S[:, [[0], [2]], [0, 2]])
    np.testing.assert_allclose(sub.Q, expected, rtol=1e-8)
    np.testing.assert_array_equal(sub.mu, ref.mu[:, [0, 2]])


def test_via_points_embed_slice():
    ref = Reference.via_points(100, {50: ([2.0, 5.0], 1.0), -1: ([3.0, 1.0], np.eye(2))})
    assert np.count_nonzero(np.abs(ref.Q).sum(axis=(1, 2))) == 2
    big = ref.embed(4, [0, 1])
    assert big.n == 4 and np.all(big.Q[:, 2:, :] == 0) and np.all(big.Q[99, :2, :2] == np.eye(2))
    assert big[40:60].T == 20 and big[40:60].Q[10, 0, 0] == 1.0
    # marginal of a free step stays free
    assert np.all(big.select([0, 1]).Q[0] == 0)


def test_validation_names_step():
    Q = np.tile(np.eye(2), (3, 1, 1))
    Q[1] = [[1.0, 2.0], [0.0, 1.0]]
    with pytest.raises(InputError, match="step 1 is not symmetric"):
        Reference(np.zeros((3, 2)), Q)
    Q[1] = -np.eye(2)
    with pytest.raises(InputError, match="step 1 is not positive semi-definite"):
        Reference(np.zeros((3, 2)), Q)
    with pytest.raises(InputError, match="expected shape"):
        Reference(np.zeros((3, 2)), np.zeros((3, 3, 3)))
    with pytest.raises(InputError, match="non-finite"):
        Reference(np.array([[0.0, np.nan]]), np.eye(2))
    with pytest.raises(InputError, match="step 0 is not positive definite"):
        covariance_to_precision(np.array([[[1.0, 0.0], [0.0, -1.0]]]), reg=0.0)


def test_immutable_and_inputs_untouched(tmp_path):
    mu = np.zeros((3, 2))
    Q = np.tile(np.eye(2), (3, 1, 1))
    ref = Reference(mu, Q, states=[0, 0, 1], dt=0.1)
    mu[0, 0] = 9.0
    assert ref.mu[0, 0] == 0.0
    with pytest.raises(ValueError):
        ref.Q[0, 0, 0] = 3.0
    ref.save(tmp_path / "r.npz")
    back = Reference.load(tmp_path / "r.npz")
    np.testing.assert_array_equal(back.Q, ref.Q)
    assert back.dt == 0.1 and back.states.tolist() == [0, 0, 1]


def test_time_window_is_a_read_only_copy_without_revalidation_cost():
    rng = np.random.default_rng(5)
    ref = Reference.from_covariances(rng.normal(size=(30, 2)), random_spd(rng, 30, 2), states=np.arange(30) // 10, dt=0.1)
    w = ref[5:15]
    np.testing.assert_array_equal(w.Q, ref.Q[5:15])
    np.testing.assert_array_equal(w.cov, ref.cov[5:15])
    assert w.states.tolist() == ref.states[5:15].tolist() and w.dt == 0.1
    assert not w.Q.flags.writeable and not np.shares_memory(w.Q, ref.Q)


def test_bad_covariances_states_reg_and_horizon_rejected():
    mu, Q = np.zeros((3, 2)), np.eye(2)
    with pytest.raises(InputError, match="Reference.cov: non-finite"):
        Reference(mu, Q, cov=np.full((3, 2, 2), np.nan))
    with pytest.raises(InputError, match="covariance at step 0 is not positive semi-definite"):
        Reference(mu, Q, cov=np.broadcast_to(-np.eye(2), (3, 2, 2)))
    cov = np.broadcast_to(np.eye(2), (3, 2, 2)).copy()
    cov[2, 0, 1] = 0.5
    with pytest.raises(InputError, match="covariance at step 2 is not symmetric"):
        Reference(mu, Q, cov=cov)
    with pytest.raises(InputError, match="step 1 has state nan"):
        Reference(mu, Q, states=[0, np.nan, 1])
    with pytest.raises(InputError, match="step 2 has state 1.5"):
        Reference(mu, Q, states=[0, 1, 1.5])
    assert Reference(mu, Q, states=[0.0, -1.0, 2.0]).states.tolist() == [0, -1, 2]  # -1: a free segment (IOC)
    with pytest.raises(InputError, match="reg must be finite and >= 0"):
        Reference.from_covariances(mu, np.broadcast_to(np.eye(2), (3, 2, 2)), reg=-1.0)
    with pytest.raises(InputError, match="reg must be finite"):
        covariance_to_precision(np.eye(2)[None], reg=np.nan)
    with pytest.raises(InputError, match="at least one step"):
        Reference(np.zeros((0, 2)), np.eye(2))
    with pytest.raises(InputError, match="dt must be finite and > 0"):
        Reference(mu, Q, dt=0.0)
    with pytest.raises(InputError, match="T must be an integer"):
        Reference.via_points(2.5, {0: ([0.0], 1.0)})


def test_indexing_past_the_end_raises():
    ref = Reference(np.arange(6.0).reshape(3, 2), np.eye(2))
    np.testing.assert_array_equal(ref[-1].mu, [[4.0, 5.0]])
    np.testing.assert_array_equal(ref[1].mu, [[2.0, 3.0]])
    for index in (3, -4, slice(5, 9), [0, 3], [-4]):
        with pytest.raises(IndexError, match="T=3"):
            ref[index]
    assert ref[1:10].T == 2  # a window that overruns is clipped, as a slice is
    with pytest.raises(IndexError):
        ref[[0.5]]


def test_load_names_the_file(tmp_path):
    (tmp_path / "bad.npz").write_bytes(b"PK\x03\x04garbage")
    with pytest.raises(DataFileError, match="bad.npz"):
        Reference.load(tmp_path / "bad.npz")
    np.savez(tmp_path / "nokey.npz", mu=np.zeros((2, 1)))
    with pytest.raises(DataFileError, match="nokey.npz: not a saved Reference .no Q"):
        Reference.load(tmp_path / "nokey.npz")
    np.savez(tmp_path / "nan.npz", mu=np.full((2, 1), np.nan), Q=np.ones((2, 1, 1)))
    with pytest.raises(DataFileError, match="nan.npz: invalid reference"):
        Reference.load(tmp_path / "nan.npz")


def test_bad_steps_raise_an_occtrl_index_error():
    # issue 15 (catalogue): a raw IndexError; now an OcctrlError that is still an IndexError
    from occtrl.exceptions import OcctrlError, OutOfRangeError

    ref = Reference(np.zeros((5, 2)), np.broadcast_to(np.eye(2), (5, 2, 2)))
    for index in (100, -100, None, "abc", 1.5, slice(4, 2)):
        with pytest.raises(OutOfRangeError) as info:
            ref[index]
        assert isinstance(info.value, IndexError) and isinstance(info.value, OcctrlError)


def test_via_points_and_embed_check_their_inputs():
    # issue 15 (catalogue): a string target or precision gave a raw float() error, a (3, 3)
    # precision for n = 2 a broadcast error, n = 10**9 a 149 GiB allocation
    ref = Reference.via_points(10, {3: (np.array([1.0, 2.0]), 5.0)})
    np.testing.assert_array_equal(ref.Q[3], 5.0 * np.eye(2))
    for target, prec in (("abc", 1.0), ([[1.0, 2.0], [3.0]], 1.0), (np.ones(2), "abc"), (np.ones(2), np.eye(3))):
        with pytest.raises(InputError, match="via_points"):
            Reference.via_points(10, {3: (target, prec)})
    with pytest.raises(InputError, match="n \\(dimension\\)"):
        Reference.via_points(10, {3: (np.ones(2), 1.0)}, n=10**9)
    with pytest.raises(InputError, match="embed: n"):
        ref.embed(10**9, [0, 1])
