import json

from occtrl import catalog


def test_ilc_dmp_error_falls_tenfold(tmp_path):
    m = catalog.get("ilc_dmp").run(tmp_path, trials=10, n_steps=200)
    assert m["reduction"] >= 10.0 and m["monotone"]  # the pass bar lives here, not in the problem
    assert json.loads((tmp_path / "metrics.json").read_text())["reduction"] == m["reduction"]
    assert (tmp_path / "ilc_dmp.png").stat().st_size > 10_000
    # the wall: the contact-force error over the demo's contact phase falls tenfold too
    assert m["wall_reduction"] >= 10.0 and m["wall_monotone"]
    assert m["wall_force_rms_last_N"] < 1.0
    assert (tmp_path / "ilc_dmp_wall.png").stat().st_size > 10_000
