"""The shared input checks (occtrl/_validation.py)."""

import numpy as np
import pytest

from occtrl._validation import MAX_COUNT, SPREAD_RANGE, check_count, check_magnitude, check_real
from occtrl.exceptions import InputError


def test_check_count_bounds_and_types():
    assert check_count(3, "k", 1, 5) == 3 and check_count(np.int64(2), "k", 1) == 2 and check_count(4.0, "k", 1) == 4
    for bad in (0, 6, 2.5, np.nan, np.inf, "3", True, None):
        with pytest.raises(InputError, match="k must be an integer in"):
            check_count(bad, "k", 1, 5)
    # integers too large for a float64 compare (10**30) and counts past MAX_COUNT are named
    # errors, not a TypeError from np.isfinite or a 7 GiB allocation further down
    for huge in (10**30, MAX_COUNT + 1, 10**9):
        with pytest.raises(InputError, match=r"n must be an integer in \[1, 1e\+08\]"):
            check_count(huge, "n")
    assert check_count(MAX_COUNT, "n") == MAX_COUNT
    with pytest.raises(InputError, match="n must be an integer >= 0"):
        check_count(-1, "n", minimum=0)


def test_check_real_accepts_0d_arrays_and_names_the_setting():
    assert check_real(np.array(2.5), "x") == 2.5 and isinstance(check_real(np.float32(1.5), "x"), float)
    for bad in ("1.0", None, 1 + 1j, np.array([1.0, 2.0]), True):
        with pytest.raises(InputError, match="x must be a finite number"):
            check_real(bad, "x")
    with pytest.raises(InputError, match=r"beta must be finite and >= 1e-06 and <= 1"):
        check_real(1e-300, "beta", minimum=1e-6, maximum=1.0)
    with pytest.raises(InputError, match=r"> 0 \(s\)"):
        check_real(0.0, "dt", strict=True, unit="s")


def test_check_magnitude_names_the_entry_whose_square_overflows():
    hi = SPREAD_RANGE[1]
    check_magnitude(np.array([[hi, -hi]]), "X")
    with pytest.raises(InputError, match=r"X: value -1e\+160 at index \[1, 0\]"):
        check_magnitude(np.array([[0.0, 1.0], [-1e160, 2.0]]), "X")
    assert np.isfinite(hi**2) and not np.isfinite((10 * hi) ** 2 * 1e10)


def test_as_array_rejects_complex_arrays_instead_of_dropping_the_imaginary_part():
    from occtrl._validation import as_array

    with pytest.raises(InputError, match="x: complex values"):
        as_array(np.array([1.0 + 1j, 2.0]), "x")
    with pytest.raises(InputError, match="x: cannot be read"):
        as_array([1.0 + 1j], "x")
    assert as_array(np.array([1 + 0j]), "z", dtype=complex)[0] == 1
