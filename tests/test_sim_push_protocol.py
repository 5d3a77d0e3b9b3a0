"""The push protocol: its push, and the search of the largest recovered impulse."""

from __future__ import annotations

import numpy as np
import pytest

from occtrl.exceptions import InputError
from occtrl.sim import MujocoPlant, PushProtocol, StandingPD


@pytest.mark.parametrize("threshold", [0.4, 23.4, 57.0, 1000.0])
def test_search_brackets_a_monotone_threshold(threshold):
    proto = PushProtocol(step=10.0, resolution=1.0, max_impulse=300.0)
    best, trials = proto.largest_recovered(lambda J: J < threshold)
    if threshold > proto.max_impulse:
        assert best == proto.max_impulse and all(ok for _, ok in trials)
        return
    assert best < threshold <= best + proto.resolution or (best == 0.0 and threshold <= proto.step)
    tried = [J for J, _ in trials]
    increasing = [J for J in tried if J % proto.step == 0]
    assert increasing == [proto.step * (i + 1) for i in range(len(increasing))]  # step, 2 step, ... first
    assert all(ok == (J < threshold) for J, ok in trials)


def test_push_and_trial():
    proto = PushProtocol()
    push = proto.push(25.0)
    np.testing.assert_allclose(push.impulse, [25.0, 0.0, 0.0])
    assert (push.frame, push.duration, push.start) == ("torso", 0.1, 0.5)
    assert proto.horizon == pytest.approx(3.1)
    plant = MujocoPlant("talos")
    tr = proto.trial(plant, StandingPD(plant.robot), 5.0)
    assert not tr.fell and tr.t[-1] == pytest.approx(proto.horizon - 10 * plant.dt)
    with pytest.raises(InputError, match="direction"):
        PushProtocol(direction=(1.0, 1.0, 0.0))
