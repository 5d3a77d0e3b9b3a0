import json

from occtrl import catalog


def test_ilc_arm_error_falls_tenfold_in_ten_trials(tmp_path):
    m = catalog.get("ilc_arm").run(tmp_path, trials=10, periods=6)
    assert m["ilc_reduction"] >= 10.0 and m["ilc_monotone"]
    assert m["eq69_factor"] < 1.0
    assert m["rc_reduction"] > 2.0
    assert json.loads((tmp_path / "metrics.json").read_text())["ilc_reduction"] == m["ilc_reduction"]
    assert (tmp_path / "ilc.png").stat().st_size > 10_000
