"""balance_push_talos in reduced settings, on the default WBC (CoM and centroidal momentum at
the top level) and flywheel MPC.

1. A two-trial search (26 N·s, then 52 N·s, and the bisection stops; shorter observation;
   any posture that stands counts): the balance MPC + WBC stands a push near the ankle
   strategy's reach, a push far beyond it ends the run cleanly with the fall and the metric
   recorded, the torques the WBC asks are within the URDF limits, and the sole normal forces
   (MuJoCo's and the WBC's) push.
2. One 20 N·s push with the full observation and the problem's recovery (stood, torso back
   within 0.3 rad of upright): the MPC recovers it, the CoM-PD baseline does not (it stands
   folded at the hips)."""

import json

import numpy as np

from occtrl import catalog


def test_push_recovered_fall_recorded_physics_kept(tmp_path):
    m = catalog.get("balance_push_talos").run(tmp_path, step=26.0, max_impulse=60.0, resolution=30.0, observe=1.2, standing=0.5,
                                              upright_tilt=3.14, html=False)  # fmt: skip
    assert [tuple(t) for t in m["trials_mpc"]] == [(26.0, True), (52.0, False)]
    assert m["max_impulse_Ns"] == 26.0
    assert (52.0, False) in [tuple(t) for t in m["trials_baseline"]]
    assert "52" in m["falls_mpc"] and "52" in m["falls_baseline"] and m["falls_mpc"]["52"]  # why it fell
    for key in ("physics_mpc", "physics_baseline"):
        p = m[key]
        assert p["torque_ratio_max"] <= 1.0 + 1e-6  # |tau| <= effort (solver tolerance)
        assert p["min_normal_force_N"] >= 0.0  # MuJoCo: the ground only pushes
        assert p["wbc_min_normal_force_N"] >= -1e-6
    assert not m["standing_fell"] and m["standing_drift_m"] < 1e-3
    assert m["shown_mpc"]["mpc_infeasible_steps"] == 0  # 26 N·s stays capturable (ankle and flywheel)
    assert set(m["final_torso_tilt_rad_mpc"]) == {"26"} and 0.0 <= m["final_torso_tilt_rad_mpc"]["26"] < np.pi
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert set(saved) >= {"max_impulse_Ns", "max_impulse_baseline_Ns", "standing_drift_m", "realtime_factor"}
    assert np.isfinite(saved["realtime_factor"]) and saved["realtime_factor"] > 0
    assert (tmp_path / "balance_push.png").stat().st_size > 20_000
    assert (tmp_path / "trajectory.npz").is_file()



def test_push_the_mpc_recovers_upright_and_the_baseline_does_not(tmp_path):
    m = catalog.get("balance_push_talos").run(tmp_path, step=20.0, max_impulse=20.0, resolution=30.0, standing=0.5, html=False)
    assert m["upright_tilt_rad"] == 0.3
    assert [tuple(t) for t in m["trials_mpc"]] == [(20.0, True)] and m["max_impulse_Ns"] == 20.0
    assert [tuple(t) for t in m["trials_baseline"]] == [(20.0, False)] and m["max_impulse_baseline_Ns"] == 0.0
    assert m["final_torso_tilt_rad_mpc"]["20"] < 0.3 < m["final_torso_tilt_rad_baseline"]["20"]
    assert m["max_impulse_no_fall_Ns"] == m["max_impulse_baseline_no_fall_Ns"] == 20.0  # both stood
    for key in ("physics_mpc", "physics_baseline"):
        assert m[key]["torque_ratio_max"] <= 1.0 + 1e-6 and m[key]["min_normal_force_N"] >= 0.0
