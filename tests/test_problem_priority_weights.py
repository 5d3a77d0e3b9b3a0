from occtrl import catalog


def test_priority_weights_learns_the_switch(tmp_path):
    m = catalog.get("priority_weights").run(tmp_path, updates=8, n_steps=30)
    # reduced run (80 rollouts): the switch is found, not yet sharpened
    assert m["ratio_to_best_constant"] < 0.1
    assert m["alpha_mean_before_switch"] > 0.9 and m["alpha_min_after_switch"] < 0.7
    assert (tmp_path / "priority_weights.png").stat().st_size > 10_000
