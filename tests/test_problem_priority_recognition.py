import json

import pytest

from occtrl import catalog


def test_priority_recognition_recovers_talos_hierarchy(tmp_path):
    m = catalog.get("priority_recognition").run(tmp_path, n_steps=100)
    for key in ("noise0", "noise0.01", "noise0.05"):
        assert m[f"{key}_consistent"] and m[f"{key}_distractors_rejected"]
        assert m[f"{key}_order"][-1] == "posture"  # in conflict with all above: ordered for sure
    assert m["noise0_final_residual"] < 1e-12 and max(m["noise0_mismatch"]) < 1e-12
    assert m["noise0_ties"][0] == ["CoM"]  # hand and CoM are both achieved: the motion cannot order them
    # with relative joint-velocity noise n, the unexplained energy is the noise's own, n^2 of the
    # motion: the hierarchy explains all of the demonstrator's motion and none of the noise
    for n in (0.01, 0.05):
        assert m[f"noise{n:g}_final_residual"] == pytest.approx(n**2, rel=0.1)
        assert max(m[f"noise{n:g}_mismatch"]) < 2 * n**2  # each level's mismatch: noise in its row space
    assert m["steps_outside_limits"] == 0
    assert json.loads((tmp_path / "metrics.json").read_text())["noise0_consistent"] is True
    assert (tmp_path / "priority_recognition.png").stat().st_size > 10_000
