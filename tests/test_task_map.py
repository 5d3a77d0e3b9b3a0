"""TaskMap: similarity from a controller's coordinates into the task space."""

from __future__ import annotations

import numpy as np
import pytest

from occtrl.exceptions import InputError
from occtrl.loops import TaskMap

PLANE = np.array([[0.0, 0.0], [-1.0, 0.0], [0.0, 1.0]])


def test_positions_vectors_and_gains_are_consistent():
    """A PD law in the controller's units, mapped, is the mapped gains applied to the
    mapped errors: ``s E K (x_ref - x) = (E K Eᵀ)(y_ref - y)`` for points of the plane."""
    tm = TaskMap([0.4, -0.1, 1.0], PLANE, 0.005)
    rng = np.random.default_rng(0)
    x, x_ref = rng.normal(size=(2, 2)) * 20
    K = rng.normal(size=(2, 2))
    lhs = tm.vector(K @ (x_ref - x))
    rhs = tm.gain(K) @ (tm.position(x_ref) - tm.position(x))
    np.testing.assert_allclose(lhs, rhs, atol=1e-14)
    np.testing.assert_allclose(tm.inverse_position(tm.position(x)), x)
    np.testing.assert_allclose(tm.inverse_vector(tm.vector(x)), x)
    np.testing.assert_allclose(tm.complement[:, 0] @ PLANE, 0.0, atol=1e-15)
    assert abs(np.linalg.norm(tm.complement[:, 0]) - 1) < 1e-15 and (tm.dim, tm.task_dim) == (2, 3)


def test_bad_maps():
    with pytest.raises(InputError, match="orthonormal"):
        TaskMap(np.zeros(3), 2 * PLANE)
    with pytest.raises(InputError, match="basis"):
        TaskMap(np.zeros(2), PLANE)
    with pytest.raises(InputError, match="scale"):
        TaskMap(np.zeros(3), PLANE, -1.0)
