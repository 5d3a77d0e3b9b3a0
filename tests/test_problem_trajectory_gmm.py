from occtrl import catalog


def test_trajectory_gmm_retrieval_is_smooth_and_exact(tmp_path):
    m = catalog.get("trajectory_gmm").run(tmp_path, T=100, n_states=6)
    assert m["c1_vs_stepwise_max_mm"] < 1e-9  # C = 1: Phi = I, the step-wise means
    assert m["eq36_vs_dense_max_mm"] < 1e-6  # banded Cholesky = dense solve
    assert m["smoothing_ratio"] < 0.3  # the dynamic features remove the steps
    assert m["retrieval_rmse_mm"] < 4.0  # close to the demo the states came from
    assert m["sigma_x_density"] > 0.9  # a full covariance from sparse operators
    assert (tmp_path / "trajectory_gmm.png").stat().st_size > 20_000
