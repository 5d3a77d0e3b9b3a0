"""TrajectoryPolicy: samples reached exactly at the sample times, min-jerk ends at rest."""

from __future__ import annotations

import numpy as np
import pytest

from occtrl.exceptions import InputError
from occtrl.loops import TrajectoryPolicy


def test_samples_are_reached_at_their_times():
    rng = np.random.default_rng(0)
    P = np.cumsum(rng.normal(size=(20, 3)), axis=0)
    pol = TrajectoryPolicy(P, 0.05, stiffness=[10.0, 20.0, 30.0])
    for j in range(19):
        ref = pol(j * 0.05 + 1e-6)
        np.testing.assert_allclose(ref.at(ref.t0)[0], P[j], atol=1e-12)
        np.testing.assert_allclose(ref.at(ref.t1)[0], P[j + 1], atol=1e-12)
    np.testing.assert_allclose(pol(0.0).damping, np.diag(2 * np.sqrt([10.0, 20.0, 30.0])))
    end = pol(5.0)
    np.testing.assert_allclose(end.position, P[-1])
    assert np.isinf(end.t1) and not end.velocity.any()


def test_min_jerk_ends_at_rest():
    pol = TrajectoryPolicy.min_jerk([0.0, 0.0], [1.0, -2.0], 1.0, 0.01)
    assert pol.duration == pytest.approx(1.0)
    np.testing.assert_allclose(pol.positions[[0, -1]], [[0, 0], [1, -2]])
    v = np.diff(pol.positions, axis=0) / 0.01
    assert np.abs(v[[0, -1]]).max() < 3e-3 and np.abs(v).max() == pytest.approx(1.875 * 2, rel=1e-2)  # peak 15/8 |Δ| / T


def test_bad_input():
    with pytest.raises(InputError, match="positions"):
        TrajectoryPolicy(np.zeros(3), 0.1)
    with pytest.raises(InputError, match="full stiffness"):
        TrajectoryPolicy(np.zeros((2, 2)), 0.1, stiffness=[[1.0, 0.5], [0.5, 1.0]])
    with pytest.raises(InputError, match="time"):
        TrajectoryPolicy(np.zeros((2, 2)), 0.1)(-0.5)
