from occtrl import catalog


def test_bimanual_mpc_reaches_the_moved_object_within_limits(tmp_path):
    m = catalog.get("mpc_bimanual_talos").run(tmp_path, n_demos=10, steps=120, settle=20, horizon=20, html=False)
    assert m["final_hand_error_mm"] < 10.0
    assert m["velocity_violation_m_s"] <= 1e-6 and m["acceleration_violation_m_s2"] <= 1e-6
    assert m["recovery_after_push_s"] < 0.5
    assert m["mpc_status_last"] == "solved"
    assert (tmp_path / "mpc_bimanual.png").stat().st_size > 10_000
