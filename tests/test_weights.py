import numpy as np
import pytest

from occtrl.exceptions import InputError
from occtrl.refine.weights import cem_weights, cost_to_go, pibb_weights, time_weights


def test_pibb_closed_form_and_equal_costs():
    c = np.array([3.0, 1.0, 2.0, 5.0])
    w = pibb_weights(c, eliteness=10)
    e = np.exp(-10 * (c - 1.0) / 4.0)
    np.testing.assert_allclose(w, e / e.sum(), rtol=1e-14)
    np.testing.assert_allclose(pibb_weights(np.full(5, 2.0)), np.full(5, 0.2))


def test_cem_and_nonfinite():
    c = np.array([4.0, np.nan, 1.0, 3.0, 2.0])
    np.testing.assert_array_equal(cem_weights(c, 2), [0, 0, 0.5, 0, 0.5])
    w = pibb_weights(c)
    assert w[1] == 0 and np.isclose(w.sum(), 1.0)
    with pytest.raises(InputError, match="non-finite"):
        pibb_weights(np.full(3, np.inf))


def test_time_weights_and_cost_to_go():
    np.testing.assert_allclose(time_weights(4), np.array([4, 3, 2, 1]) / 10)
    np.testing.assert_array_equal(cost_to_go(np.array([[1.0, 2.0, 3.0]])), [[6.0, 5.0, 3.0]])
