import concurrent.futures as cf

import numpy as np
import pytest

from occtrl.ds.benchmark import evaluate, format_tables, make_policy, run_benchmark, single_pattern_names
from occtrl.exceptions import InputError


def test_single_pattern_names_are_26():
    names = single_pattern_names()
    assert len(names) == 26 and "Snake" in names and not any(n.startswith("Multi") for n in names)


def test_sweep_on_any_executor_gives_metrics_in_range():
    params = {"diffeo": {"n_iter": 30, "n_points": 50}}
    with cf.ThreadPoolExecutor(max_workers=1) as ex:
        res = run_benchmark(["Line"], ["diffeo"], params=params, executor=ex, progress=False, horizon=3.0)
    (r,) = res
    assert "error" not in r, r
    assert 0 < r["rmse"] < 50 and 0 <= r["cos"] <= 2 and r["dtw"] > 0 and r["sea"] >= 0
    assert r["conv"] == 1.0 and r["conv_demo"] == 1.0 and r["n_starts"] == 48
    direct = evaluate("Line", "diffeo", params["diffeo"], horizon=3.0)
    assert direct["rmse"] == pytest.approx(r["rmse"]) and direct["dtw"] == pytest.approx(r["dtw"])
    text = format_tables(res)
    assert "Line" in text and "mean" in text


def test_errors_are_reported_per_task_and_bad_method_rejected():
    with cf.ThreadPoolExecutor(max_workers=1) as ex:
        (r,) = run_benchmark(["NoSuchShape"], ["diffeo"], executor=ex, progress=False)
    assert "error" in r and "NoSuchShape" in r["error"]
    with pytest.raises(InputError, match="unknown method"):
        run_benchmark(["Line"], ["nope"], progress=False)
    with pytest.raises(InputError, match="unknown method"):
        make_policy("nope")
    assert np.isfinite(1.0)
