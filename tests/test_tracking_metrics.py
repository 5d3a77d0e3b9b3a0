"""Tracking metrics against closed forms on synthetic runs."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize

import occtrl as oc
from occtrl.exceptions import InputError
from occtrl.loops import LoopRun, push_response, recovery_time, tracking_rms
from occtrl.loops.tracking_metrics import frame_drift, joint_limit_margins


def synthetic(t, positions, reference=None):
    n = len(t)
    reference = np.zeros_like(positions) if reference is None else reference
    return LoopRun("kinematic", ("f",), t, np.zeros((n, 1)), positions, np.zeros_like(positions), reference, np.zeros_like(positions),
                   np.zeros(n), np.zeros(n, dtype=bool), ("solved",) * n)  # fmt: skip


def test_push_response_of_a_critically_damped_deviation():
    """δ(t) = d v t e^{-w t} from t_p: peak v / (w e) at 1 / w; |δ| falls below 10 % of the
    peak where w t e^{-w t} = 0.1 / e (the root after the peak)."""
    dt, t_p, w, v = 1e-4, 0.3, 6.0, 0.2
    t = np.arange(0, 2.0, dt)
    d = np.array([0.0, 0.6, 0.8])
    s = np.clip(t - t_p, 0, None)
    pushed = synthetic(t, np.outer(v * s * np.exp(-w * s), d) + [1.0, 2.0, 3.0])
    nominal = synthetic(t, np.tile([1.0, 2.0, 3.0], (len(t), 1)))
    r = push_response(pushed, nominal, 2 * d, t_p)
    assert r.peak == pytest.approx(v / (w * np.e), rel=1e-6) and r.peak_time == pytest.approx(1 / w, abs=dt)
    root = scipy.optimize.brentq(lambda x: w * x * np.exp(-w * x) - 0.1 / np.e, 1 / w, 5.0)
    assert r.return_time == pytest.approx(root, abs=2 * dt)
    assert r.final == pytest.approx(v * (t[-1] - t_p) * np.exp(-w * (t[-1] - t_p)), rel=1e-6)
    with pytest.raises(InputError, match="no match"):
        push_response(pushed, synthetic(t[:100], np.zeros((100, 3))), d, t_p)


def test_tracking_rms_and_recovery():
    t = np.arange(10) * 0.1
    e = np.arange(10.0)
    run = synthetic(t, np.column_stack([e, np.zeros(10), np.zeros(10)]))
    assert tracking_rms(run, 0.2, 0.5) == pytest.approx(np.sqrt(np.mean(e[2:5] ** 2)))
    assert recovery_time(np.r_[5.0, 5.0, 1.0, 0.5], np.array([0.0, 0.1, 0.2, 0.3]), 0.05, 0.8) == pytest.approx(0.25)
    assert recovery_time(np.ones(3), np.arange(3.0), 0.0, 0.5) == np.inf


def test_joint_limits_and_drift():
    robot = oc.robots.load("talos")
    q = np.array(robot.q0)
    q2 = q.copy()
    i = 7 + 14  # an arm joint
    q2[i] = robot.upper[i] - 0.01
    margin, violation = joint_limit_margins(robot, np.array([q, q2]))
    assert margin == pytest.approx(0.01) and violation == 0.0
    q3 = q.copy()
    q3[i] = robot.upper[i] + 0.02
    assert joint_limit_margins(robot, np.array([q, q3]))[1] == pytest.approx(0.02)
    moved = q.copy()
    moved[1] += 0.01  # the whole robot 1 cm along y: the base (world-aligned at q0) drifts 1 cm along its y
    assert frame_drift(robot, q, moved, ["base"]) == pytest.approx(0.01, rel=1e-12)
    assert frame_drift(robot, q, moved, ["left_foot", "right_hand"]) <= 0.01 + 1e-12
