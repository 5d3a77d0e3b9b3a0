from occtrl import catalog


def test_ioc_recovers_weights_on_noiseless_demos_and_degrades_with_noise(tmp_path):
    m = catalog.get("ioc_experiment").run(tmp_path, n_demos=5, T=30, bilevel=True)
    assert m["kkt/noise_0/max_rel_error"] < 0.05
    assert m["bilevel/noise_0/max_rel_error"] < 0.05
    assert m["bilevel/noise_0.002/max_rel_error"] < 0.5  # graceful: still informative
    for noise in (0, 0.002, 0.01, 0.03):  # solver outcomes are recorded, every bilevel fit converged
        assert m[f"bilevel/noise_{noise:g}/converged"], m[f"bilevel/noise_{noise:g}/solver_status"]
    assert m["bilevel/noise_0.01/max_rel_error"] < 0.3  # no spike (it was 6.9e5 at the defaults)
    assert (tmp_path / "ioc.png").exists() and (tmp_path / "ioc_table.md").read_text().count("|") > 20
