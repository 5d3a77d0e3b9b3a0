"""The push protocol: its push, and the search of the largest recovered impulse."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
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


def test_recovered_needs_upright_when_asked():
    plant = MujocoPlant("talos")
    proto = PushProtocol(upright_tilt=0.3)
    tr = proto.trial(plant, StandingPD(plant.robot), 5.0)
    assert proto.final_tilt(plant, tr) < 0.05 and proto.recovered(plant, tr)
    # the same trajectory with the torso pitched by 0.5 rad at its last sample: not upright
    # the same trajectory with the floating base (so the torso) pitched by 0.5 rad at its end
    q = tr.q.copy()
    R_end = plant.robot.frame_placement(q[-1], "torso").rotation
    base = pin.XYZQUATToSE3(q[-1, :7])
    base.rotation = pin.exp3(np.array([0.0, 0.5, 0.0])) @ base.rotation
    q[-1, :7] = pin.SE3ToXYZQUAT(base)
    bent = dataclasses.replace(tr, q=q)
    pitched = np.linalg.norm(pin.log3(plant.robot.frame_placement(q[-1], "torso").rotation @ R_end.T))
    assert pitched == pytest.approx(0.5, abs=1e-9)
    assert proto.final_tilt(plant, bent) == pytest.approx(0.5, abs=0.05)  # it stood within 0.05 rad
    assert not proto.recovered(plant, bent) and PushProtocol().recovered(plant, bent)
    assert not proto.recovered(plant, dataclasses.replace(tr, fall_time=1.0, fall_reason="base height"))
    with pytest.raises(InputError, match="upright_tilt"):
        PushProtocol(upright_tilt=0.0)
