from occtrl import catalog


def test_stable_methods_settle_and_beat_the_seds_accuracy_bar_on_snake(tmp_path, capsys):
    m = catalog.get("lasa_ds_benchmark").run(tmp_path, shapes="Snake", workers=1, figure_shapes="", horizon=10.0)
    s = m["mean_single_pattern"]
    for method in ("seds", "clf_dm", "diffeo"):
        assert s[method]["conv"] == 1.0 and s[method]["conv_demo"] == 1.0, method  # every start settles
        assert m[f"{method}/conv"] == s[method]["conv"]  # scalar summaries for the command line
    assert s["clf_dm"]["rmse"] <= 5.02  # MATLAB SEDS on Snake: 5.02 mm/s (ds-opt's published mean of 10 runs)
    assert s["gmr_ds"]["conv"] < 1.0  # the unstable baseline does not always converge
    tables = (tmp_path / "tables.txt").read_text()
    assert tables.count("Snake") >= 1 and "-- 1 single-pattern shape\n" in tables
    # issue 15 item 4: a line per finished task and a summary, not a silent minute
    err = capsys.readouterr().err
    assert err.count("LASA DS benchmark ") == 4 and "4/4" in err
    assert "mean over 1 single-pattern shape" in err and "CLF-DM" in err
