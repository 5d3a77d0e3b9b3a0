"""hsmm_wbc_talos in reduced settings: physics holds (torques within the limits as
commanded, soles pushing, no fall) and every metric is what the saved arrays give."""

from __future__ import annotations

import json

import numpy as np
import pytest

import occtrl as oc
from occtrl import catalog
from occtrl.sim import Trajectory


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    out = tmp_path_factory.mktemp("hsmm_wbc_talos")
    m = catalog.get("hsmm_wbc_talos").run(out, T=60, time_scale=0.25, approach=0.5, settle=0.1, hold=0.1, n_phases=1, window=0.3, html=False)
    return out, m


def test_physics_holds(result):
    out, m = result
    robot = oc.robots.load("talos")
    effort = np.array(robot.model.effortLimit[6:])
    effort[~(effort > 0)] = 0.0
    tr = Trajectory.load(out / "trajectory.npz")
    pushes = np.load(out / "pushes.npz")
    taus = [tr.tau] + [pushes[f"tau_{i}"] for i in range(2)]
    commanded = [tr.extra["tau_commanded"]] + [pushes[f"tau_commanded_{i}"] for i in range(2)]
    for tau, cmd in zip(taus, commanded):
        assert np.all(np.abs(tau) <= effort + 1e-12)
        np.testing.assert_array_equal(tau, cmd)  # never clamped by the plant
    forces = [tr.contact_forces] + [pushes[f"contact_forces_{i}"] for i in range(2)]
    assert min(f[:, :, 2].min() for f in forces) >= 0.0
    assert not tr.fell and m["falls"] == 0
    assert m["torque_limit_ratio"] <= 1.0 and not m["torques_clamped"] and m["min_normal_force_N"] >= 0.0


def test_metrics_are_the_saved_arrays(result):
    out, m = result
    assert json.loads((out / "metrics.json").read_text())["hand_rms_mm"] == pytest.approx(m["hand_rms_mm"])
    robot = oc.robots.load("talos")
    tr = Trajectory.load(out / "trajectory.npz")
    hand = np.array([robot.frame_placement(q, "right_hand").translation for q in tr.q])
    t0, t1 = m["plan_window_s"]
    rows = (tr.t >= t0 - 1e-9) & (tr.t < t1 - 1e-9)
    err = np.linalg.norm(hand[rows] - tr.extra["reference_position"][rows], axis=1)
    assert m["hand_rms_mm"] == pytest.approx(1e3 * np.sqrt(np.mean(err**2)), rel=1e-9)
    assert m["realtime_factor"] == pytest.approx(tr.realtime_factor)
    # compliance ratio: the pushed windows against the unpushed hand at the same times
    z = np.load(out / "pushes.npz")
    peaks = []
    for i in range(2):
        t, d, start = z[f"t_{i}"], z[f"direction_{i}"], float(z[f"start_{i}"])
        after = t >= start - 1e-9
        j = np.searchsorted(tr.t, t[after] - 1e-9)
        pushed = np.array([robot.frame_placement(q, "right_hand").translation for q in z[f"q_{i}"][after]])
        peaks.append(((pushed - hand[j]) @ d).max())
        assert np.linalg.norm(z[f"impulse_{i}"]) == pytest.approx(1.0)
    assert m["compliance_ratio"] == pytest.approx(peaks[0] / peaks[1], rel=1e-9)
    assert m["deviations"][0]["direction"] == "low" and m["deviations"][1]["direction"] == "high"
    for f in ("hsmm_wbc.png", "tracking.png"):
        assert (out / f).stat().st_size > 10_000
