"""PolicySequence: each phase on its own clock, references cut at the next start."""

from __future__ import annotations

import numpy as np
import pytest

from occtrl.exceptions import InputError
from occtrl.loops import PolicySequence, TrajectoryPolicy


def test_phases_switch_and_shift():
    a = TrajectoryPolicy(np.zeros((1, 2)), 0.1, stiffness=1.0)
    b = TrajectoryPolicy(np.array([[1.0, 0.0], [2.0, 0.0], [3.0, 0.0]]), 0.1, stiffness=4.0)
    seq = PolicySequence([(0.0, a), (0.35, b)])
    r = seq(0.2)
    assert r.t1 == pytest.approx(0.35) and r.stiffness[0, 0] == 1.0  # the holding phase, cut at the switch
    r = seq(0.35)
    assert r.t0 == pytest.approx(0.35) and r.stiffness[0, 0] == 4.0
    np.testing.assert_allclose(r.at(0.45)[0], [2.0, 0.0])  # b's sample 1 at its own t = 0.1
    assert seq.phase_at(0.34) == 0 and seq.phase_at(0.35) == 1


def test_bad_phases():
    a = TrajectoryPolicy(np.zeros((1, 1)), 0.1)
    for phases in ([], [(0.1, a)], [(0.0, a), (0.0, a)]):
        with pytest.raises(InputError):
            PolicySequence(phases)
    with pytest.raises(InputError, match="callable"):
        PolicySequence([(0.0, 3)])
