import json

from occtrl import problems


def test_priority_recognition_recovers_talos_hierarchy(tmp_path):
    m = problems.get("priority_recognition").run(tmp_path, n_steps=100)
    assert m["noise0_order_correct"] and m["noise0_distractor_rejected"]
    assert m["noise0_final_residual"] < 1e-12 and max(m["noise0_mismatch"]) < 1e-12
    assert m["noise0.01_order_correct"] and m["noise0.01_distractor_rejected"]
    assert m["noise0.01_final_residual"] < m["residual_threshold"]
    assert m["steps_outside_limits"] == 0
    assert json.loads((tmp_path / "metrics.json").read_text())["noise0_order_correct"] is True
    assert (tmp_path / "priority_recognition.png").stat().st_size > 10_000
