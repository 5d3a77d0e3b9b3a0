from occtrl import catalog


def test_gmr_spans_linear_to_kernel_regression(tmp_path):
    m = catalog.get("gmr_kernel").run(tmp_path, n_demos=2, step=40)
    # K = 1 is the least-squares line, K = N with diagonal kernels is Nadaraya-Watson (closed forms)
    assert m["k1_vs_least_squares_max_mm"] < 1e-6
    assert m["kernel_vs_nadaraya_watson_max_mm"] < 1e-6
    # more local models fit the data better
    assert m["rmse_few_mm"] < 0.5 * m["rmse_k1_mm"]
    assert m["rmse_kernel_mm"] < m["rmse_few_mm"]
    assert (tmp_path / "gmr_kernel.png").stat().st_size > 20_000
