import json

import pytest

from occtrl import catalog


def test_main_job_is_the_default_and_meets_its_thresholds(tmp_path):
    prob = catalog.get(None)
    assert prob.name == "hsmm_lqt_talos"
    m = prob.run(tmp_path, T=100, approach_steps=25, html=False)
    assert m["hand_tracking_rms_mm"] <= 5.0
    assert m["feet_drift_m"] <= 1e-6
    assert m["joint_limits_ok"] and m["joint_limit_violation_rad"] <= 1e-9 and m["joint_limit_margin_rad"] >= 0
    assert m["reproduction_rms_to_demos_mm"] < 5.0  # the Snake spans about 45 mm
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert saved["hand_tracking_rms_mm"] == pytest.approx(m["hand_tracking_rms_mm"])
    for f in ("hsmm_lqt.png", "activation.png", "hand_path.png", "index.html"):
        assert (tmp_path / f).stat().st_size > 1000
