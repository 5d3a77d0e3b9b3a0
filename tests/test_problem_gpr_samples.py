from occtrl import catalog


def test_gpr_samples_fig7(tmp_path):
    m = catalog.get("gpr_samples").run(tmp_path, n_samples=3)
    # the posterior is tight at the data for both kernels (noise ~ 0.05^2)
    assert m["RBF_max_std_at_data"] < 0.1 and m["periodic_max_std_at_data"] < 0.1
    # the data are two periods of a sine: the periodic kernel explains them better
    assert m["periodic_log_marginal_likelihood"] > m["RBF_log_marginal_likelihood"]
    assert (tmp_path / "gpr_samples.png").stat().st_size > 20_000
