from occtrl import catalog


def test_stable_methods_converge_and_beat_the_seds_accuracy_bar_on_snake(tmp_path):
    m = catalog.get("lasa_ds_benchmark").run(tmp_path, shapes="Snake", workers=1, figure_shapes="", progress=False)
    s = m["mean_single_pattern"]
    for method in ("seds", "clf_dm", "diffeo"):
        assert s[method]["conv"] == 1.0 and s[method]["conv_demo"] == 1.0, method  # every start converges
    assert s["clf_dm"]["rmse"] <= 5.02  # MATLAB SEDS on Snake: 5.02 mm/s
    assert s["gmr_ds"]["conv"] < 1.0  # the unstable baseline does not always converge
    assert (tmp_path / "tables.txt").read_text().count("Snake") >= 1
