"""Linear constraints of the MPC (occtrl/control/linear_constraint.py)."""

import numpy as np
import pytest

from occtrl.control import LinearConstraint
from occtrl.exceptions import InputError


def test_bounds_broadcast_from_scalars_and_wrong_sizes_are_named():
    # issue 15 (catalogue): a bound of the wrong size gave numpy's "operands could not be
    # broadcast together with remapped shapes"
    G = np.array([[1.0, 0.0], [0.0, 1.0]])
    c = LinearConstraint(G=G, upper=2.0, lower=[-1.0, -3.0])
    np.testing.assert_array_equal(c.upper, [2.0, 2.0])
    np.testing.assert_array_equal(c.lower, [-1.0, -3.0])
    assert np.isinf(LinearConstraint(G=G, upper=1.0).lower).all()  # one-sided: -inf is "no bound"
    for bad in (np.ones(7), np.ones((2, 2)), "abc"):
        with pytest.raises(InputError, match="constraint.upper"):
            LinearConstraint(G=G, upper=bad)
        with pytest.raises(InputError, match="constraint.lower"):
            LinearConstraint(G=G, lower=bad)
