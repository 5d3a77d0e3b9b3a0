from occtrl import catalog


def test_hsmm_lqt_reproduces_from_perturbed_starts(tmp_path):
    m = catalog.get("hsmm_lqt").run(tmp_path, n_demos=3, T=100, n_states=5, n_repro=3)
    assert m["reproduction_rmse_mm"] < 1.5  # nominal reproduction against the demos' mean
    assert m["reproduction_rmse_mm"] < m["demo_spread_rmse_mm"]
    assert m["final_error_max_mm"] < 1.5  # every perturbed start reaches the end
    assert m["recursive_vs_batch_max"] < 1e-6  # Riccati feedback = batch least squares
    # minimal intervention: the more precise the reference, the stiffer the position feedback
    assert m["gain_precision_rank_correlation"] > 0.4
    for name in ("hsmm_lqt.png", "hsmm_lqt_precision.png"):
        assert (tmp_path / name).stat().st_size > 20_000
