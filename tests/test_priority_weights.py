import numpy as np
import pytest

from occtrl.exceptions import InputError
from occtrl.ik import IK, FrameTask
from occtrl.refine.priority_weights import ConflictingTasksCost, PriorityProfile
from occtrl.robots import planar_arm


def test_profile_is_a_sigmoid_of_normalized_rbfs():
    p = PriorityProfile(5, 30)
    np.testing.assert_allclose(p.Phi.sum(axis=1), 1.0)  # partition of unity (eq. 8)
    th = np.array([-3.0, -1.0, 0.0, 1.0, 800.0])
    a = p(th)
    np.testing.assert_allclose(a, 1.0 / (1.0 + np.exp(-(p.Phi @ th))), atol=1e-15)
    assert np.all((a >= 0) & (a <= 1)) and np.isfinite(p(-th * 1e3)).all()
    np.testing.assert_allclose(p(np.stack([th, -th])), np.stack([a, 1 - a]), atol=1e-15)
    with pytest.raises(InputError):
        p(np.zeros(4))


def _cost(T=20):
    robot = planar_arm(3)
    a = FrameTask(robot, "tool", mask=(1, 1, 0, 0, 0, 0), gain=0.3, )
    b = FrameTask(robot, "link3", mask=(1, 1, 0, 0, 0, 0), gain=0.3)
    a.set_target(np.array([0.9, 0.6, 0.0]))
    b.set_target(np.array([0.2, 0.8, 0.0]))
    ik = IK(robot, levels=[[a], [b]], mode="nullspace", correct_top_level=False)
    wa, wb = np.zeros(T), np.zeros(T)
    wa[-1] = wb[-1] = 1.0
    return ConflictingTasksCost(ik, a, b, None, None, wa, wb, np.array([0.3, 0.6, 0.6]), 0.05, PriorityProfile(4, T))


def test_strict_priority_keeps_task_a_and_zero_priority_favours_b():
    c = _cost()
    strict = c.rollout(np.full(4, 40.0))  # alpha ~ 1
    none = c.rollout(np.full(4, -40.0))  # alpha ~ 0
    assert strict["e_a"][-1] < 1e-3 < strict["e_b"][-1]  # A reached, B in conflict
    assert none["e_b"][-1] < 1e-3 < none["e_a"][-1]  # B reached, A given up
    # the cost is the weighted sum of the squared errors
    assert c(np.full(4, 40.0)) == pytest.approx(strict["e_a"][-1] ** 2 + strict["e_b"][-1] ** 2)


def test_intermediate_priority_trades_off_continuously():
    c = _cost()
    eb = [c.rollout(np.full(4, z))["e_b"][-1] for z in (-40.0, 0.0, 1.5, 40.0)]
    assert eb[0] <= eb[1] + 1e-9 and eb[1] <= eb[2] + 1e-9 and eb[2] <= eb[3] + 1e-9


def test_bad_weights():
    c = _cost()
    with pytest.raises(InputError, match="weights_a"):
        ConflictingTasksCost(c.ik, c.task_a, c.task_b, None, None, -np.ones(20), np.ones(20), c.q0, 0.05, c.profile)
    with pytest.raises(InputError, match="last two levels"):
        ConflictingTasksCost(c.ik, c.task_b, c.task_a, None, None, np.ones(20), np.ones(20), c.q0, 0.05, c.profile)
