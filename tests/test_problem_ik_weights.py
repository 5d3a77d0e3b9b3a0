from occtrl import catalog


def test_weighted_ik_matches_fig16_closed_forms(tmp_path):
    m = catalog.get("ik_weights").run(tmp_path, steps=100)
    # the weighted QP step equals the chapter's right / left weighted pseudoinverses
    assert m["right_pinv_rel_error"] < 1e-4
    assert m["left_pinv_rel_error"] < 1e-4
    # joint-space weights: the task is reached whatever the weights, a down-weighted joint moves less
    assert max(m["tool_error_joint_weights_mm"]) < 5.0
    assert m["joint1_travel_ratio"] < 0.5 and m["joint3_travel_ratio"] < 0.5
    # task-space weights: the heavier task wins the conflict
    tool, j3 = m["tool_error_task_weights_mm"], m["joint3_error_task_weights_mm"]
    assert tool[1] < 20.0 and j3[2] < 20.0
    assert tool[1] < 0.1 * j3[1] and j3[2] < 0.1 * tool[2]
    assert abs(tool[0] - j3[0]) < 0.05 * tool[0]  # equal weights: the error is shared
    assert (tmp_path / "ik_weights.png").stat().st_size > 20_000
