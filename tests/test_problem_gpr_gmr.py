from occtrl import catalog


def test_gpr_confidence_against_gmr_variation(tmp_path):
    m = catalog.get("gpr_gmr").run(tmp_path, T=40, n_demos=3)
    assert m["gpr_rmse_observed_mm"] < 1.5 and m["gmr_rmse_observed_mm"] < 1.5
    # GPR: confidence of the mean estimate, small on data, growing over the missing portion
    assert m["gpr_std_gap_over_observed"] > 1.5
    assert m["gpr_std_observed_mm"] < 0.5 * m["demo_spread_mm"]
    # GMR: the variation across demos, with coordination (full output covariances)
    assert 0.5 < m["gmr_std_observed_mm"] / m["demo_spread_mm"] < 2.0
    assert m["gmr_max_abs_correlation"] > 0.5
    assert (tmp_path / "gpr_gmr.png").stat().st_size > 20_000
