import numpy as np

import occtrl as oc
from occtrl import catalog
from occtrl.sim import Trajectory


def test_bimanual_mpc_reaches_the_moved_object_within_limits(tmp_path):
    m = catalog.get("mpc_bimanual_talos").run(tmp_path, n_demos=10, steps=120, settle=20, horizon=20, html=False, plant="kinematic")
    assert m["final_hand_error_mm"] < 10.0
    assert m["velocity_violation_m_s"] <= 1e-6 and m["acceleration_violation_m_s2"] <= 1e-6
    assert m["recovery_after_push_s"] < 0.5
    assert m["mpc_status_last"] == "solved"
    assert (tmp_path / "mpc_bimanual.png").stat().st_size > 10_000


def test_bimanual_mpc_on_the_physical_plant(tmp_path):
    """Reduced: MuJoCo Talos, the MPC through the inverse dynamics, a 10 N·s torso push:
    no fall, torques within the limits as commanded, soles pushing, the grasp reached."""
    m = catalog.get("mpc_bimanual_talos").run(tmp_path, n_demos=6, steps=100, settle=15, horizon=15, html=False, push_impulse=10.0,
                                             compare_unpushed=False)  # fmt: skip
    assert m["plant"] == "mujoco" and not m["fell"]
    tr = Trajectory.load(tmp_path / "trajectory.npz")
    effort = np.array(oc.robots.load("talos").model.effortLimit[6:])
    effort[~(effort > 0)] = 0.0
    assert np.all(np.abs(tr.tau) <= effort + 1e-12)
    np.testing.assert_array_equal(tr.tau, tr.extra["tau_commanded"])
    assert tr.contact_forces[:, :, 2].min() >= 0.0 and m["min_normal_force_N"] >= 0.0
    assert m["acceleration_violation_m_s2"] <= 1e-6
    assert m["final_hand_error_mm"] < 15.0, m["final_hand_error_mm"]
    assert m["realtime_factor"] == tr.realtime_factor
