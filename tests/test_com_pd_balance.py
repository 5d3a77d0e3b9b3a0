"""ComPDBalance: standing unpushed holds the CoM; a push: the CoM task's reference stays the
standing CoM, torques within the limits, the ground only pushes; the record is the
inverse dynamics' own."""

import numpy as np
import pytest

from occtrl.loops import ComPDBalance
from occtrl.sim import MujocoPlant, Push, run


@pytest.fixture(scope="module")
def plant():
    return MujocoPlant("talos")


@pytest.mark.parametrize("momentum_damping", [None, 5.0])
def test_pushed_and_standing(plant, momentum_damping):
    ctrl = ComPDBalance(plant, 200.0, momentum_damping=momentum_damping)
    plant.reset()
    c0 = plant.com()
    target = ctrl.com.task.target.copy()
    ratios = []

    def spy(t, x):
        tau = ctrl(t, x)
        lim = ctrl.wbc.effort_limit
        ratios.append(np.max(np.abs(tau)[lim > 0] / lim[lim > 0]))
        return tau

    tr = run(plant, spy, 0.5, [Push("torso", [15.0, 0.0, 0.0], 0.1, 0.1)], record_every=10)
    assert not tr.fell
    np.testing.assert_allclose(ctrl.com.task.target, target)  # fixed: no plan
    np.testing.assert_allclose(target, plant.robot.com(plant.q0))
    assert np.all(ctrl.com.velocity == 0) and np.all(ctrl.com.acceleration == 0)
    rep = ctrl.report()
    assert rep["torque_ratio_max"] == pytest.approx(max(ratios))
    assert rep["torque_ratio_max"] <= 1.0 + 1e-6
    assert rep["wbc_min_normal_force_N"] >= -1e-6 and (tr.contact_forces[..., 2] >= 0).all()
    assert ctrl.steps == 500
    assert np.linalg.norm((plant.com() - c0)[:2]) < 0.03
