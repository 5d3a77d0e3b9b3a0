from occtrl import catalog


def test_fig4_panels_converge(tmp_path):
    m = catalog.get("fig4_ds").run(tmp_path, grid=20)
    assert not m["omitted"] and len(m["panels"]) == 5
    for name, r in m["methods"].items():
        if "converged" in r:
            assert r["converged"], name
            assert r["dtw_to_mean_demo_per_sample_mm"] < 15.0, name
        else:  # time-driven panels (DMP, LQT + HSMM) end near the target
            assert r["final_distance_mm"] < 5.0, name
    assert (tmp_path / "fig4_ds.png").stat().st_size > 50_000
