from occtrl import catalog


def test_dmp_with_gmr_forcing_reproduces_and_reaches_goals(tmp_path):
    m = catalog.get("dmp_gmr").run(tmp_path, n_demos=3, T=200)
    assert m["gmr_rmse_mm"] < 3.0  # reproductions from each demo's start
    assert m["gmr_over_lwr"] < 0.6  # EM-placed Gaussians beat as many fixed RBFs
    assert m["goal_error_mm"] < 1.0
    assert m["new_goal_error_mm"] < 1.0
    assert (tmp_path / "dmp_gmr.png").stat().st_size > 20_000
