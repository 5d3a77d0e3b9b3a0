from occtrl import catalog


def test_lwr_local_to_global_all_fit(tmp_path):
    m = catalog.get("lwr_local_global").run(tmp_path, T=200)
    assert m["max_rmse_mm"] < 2.0  # every (K, degree) pair fits the movement
    assert m["rmse_K16_deg1_mm"] < 0.6  # many local lines fit best
    # K = 1 is plain polynomial least squares (numpy's scaled-domain fit)
    assert m["global_vs_polyfit_max_mm"] < 1e-6
    assert (tmp_path / "lwr_local_global.png").stat().st_size > 20_000
