import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from occtrl.exceptions import InputError
from occtrl.refine import CovarianceUpdate


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from(["fixed", "decay", "adapt"]), st.floats(1e-6, 1.0))
def test_never_indefinite_nor_below_floor(seed, mode, floor):
    rng = np.random.default_rng(seed)
    upd = CovarianceUpdate(mode, decay=0.5, learning_rate=0.7, floor=floor)
    cov = np.eye(4)
    for _ in range(20):
        eps = rng.normal(size=(2, 4)) * 1e-9  # rank-deficient, nearly collapsed sample covariance
        cov = upd(cov, eps.T @ eps)
        assert np.linalg.eigvalsh(cov).min() >= floor * (1 - 1e-9)
        np.testing.assert_array_equal(cov, cov.T)


def test_adapt_is_low_pass():
    upd = CovarianceUpdate("adapt", learning_rate=0.25, floor=0.0)
    np.testing.assert_allclose(upd(np.eye(2), 3 * np.eye(2)), 1.5 * np.eye(2))


def test_bad_settings():
    with pytest.raises(InputError):
        CovarianceUpdate("grow")
    with pytest.raises(InputError):
        CovarianceUpdate(learning_rate=2.0)


def test_floor_eigenvalues_checks_its_inputs():
    # issue 15 (catalogue): a vector or None gave AttributeError/LinAlgError, NaN a NaN matrix
    from occtrl.refine import floor_eigenvalues

    np.testing.assert_allclose(floor_eigenvalues(np.diag([1.0, 1e-9]), 1e-6), np.diag([1.0, 1e-6]))
    for cov in (np.ones(2), None, "abc", np.empty((0, 0)), np.array([[1.0, np.nan], [np.nan, 1.0]]), np.ones((2, 3))):
        with pytest.raises(InputError, match="cov"):
            floor_eigenvalues(cov, 1e-6)
    for floor in (np.nan, np.inf, -1.0, None):
        with pytest.raises(InputError, match="floor"):
            floor_eigenvalues(np.eye(2), floor)
