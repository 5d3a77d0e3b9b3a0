from occtrl import catalog


def test_promp_via_points_tracked_by_lqt(tmp_path):
    m = catalog.get("promp_lqt").run(tmp_path, T=120)
    assert m["via_error_promp_mm"] < 0.5  # the conditioned mean passes the via-points
    assert m["via_error_lqt_mm"] < 0.5  # and so does the LQT tracking of its Reference
    assert m["posterior_sd_at_via_mm"] < 0.2 * m["prior_sd_at_via_mm"]
    # two points of a held-out demo bring the whole mean closer to that demo
    assert m["posterior_rmse_to_held_out_mm"] < 0.8 * m["prior_rmse_to_held_out_mm"]
    assert m["lqt_vs_promp_rmse_mm"] < 1.5
    assert m["via_precision_over_median"] > 3.0
    assert (tmp_path / "promp_lqt.png").stat().st_size > 20_000
