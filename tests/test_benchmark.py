import concurrent.futures as cf

import numpy as np
import pytest

from occtrl.data import lasa
from occtrl.ds.benchmark import dtwd_published, evaluate, format_tables, make_policy, run_benchmark, simulate_until_still, single_pattern_names
from occtrl.ds.policy import Policy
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
    assert 0 < r["rmse"] < 50 and 0 <= r["cos"] <= 2 and r["dtw"] > 0 and r["dtw_pub"] > 0 and r["sea"] >= 0
    assert r["rmse_pub"] == pytest.approx(r["rmse"], rel=0.05)  # every second test sample: nearly the same
    assert r["conv"] == 1.0 and r["conv_demo"] == 1.0 and r["n_starts"] == 48
    direct = evaluate("Line", "diffeo", params["diffeo"], horizon=3.0)
    assert direct["rmse"] == pytest.approx(r["rmse"]) and direct["dtw"] == pytest.approx(r["dtw"])
    text = format_tables(res)
    assert "Line" in text and "mean" in text
    # issue 15 item 4: the header counts the shapes that ran and the DTW says its unit
    assert "-- 1 single-pattern shape\n" in text and "26" not in text
    assert "DTW, ours [mm summed over the warping path" in text and "DTWD, ds-opt protocol" in text


def test_errors_are_reported_per_task_and_bad_method_rejected():
    with cf.ThreadPoolExecutor(max_workers=1) as ex:
        (r,) = run_benchmark(["NoSuchShape"], ["diffeo"], executor=ex, progress=False)
    assert "error" in r and "NoSuchShape" in r["error"]
    with pytest.raises(InputError, match="unknown method"):
        run_benchmark(["Line"], ["nope"], progress=False)
    with pytest.raises(InputError, match="unknown method"):
        make_policy("nope")


class _Toward(Policy):
    """xdot = -a (x - x*) towards the LASA target (the origin)."""

    def __init__(self, a=1.5):
        self.a, self.attractor = a, np.zeros(2)
        self._mark_fitted()

    def _config(self):
        return {"a": self.a}

    def _velocity(self, x):
        return -self.a * x


def _naive_dtw(a, b):
    C = np.full((len(a) + 1, len(b) + 1), np.inf)
    C[0, 0] = 0.0
    for i in range(1, len(a) + 1):
        d = np.linalg.norm(b - a[i - 1], axis=1)
        for j in range(1, len(b) + 1):
            C[i, j] = d[j - 1] + min(C[i - 1, j], C[i, j - 1], C[i - 1, j - 1])
    return C[-1, -1]


def test_published_dtwd_follows_ds_opts_protocol():
    # evaluate_SEDS.m written out: subsample by 2, start at the 20th subsampled sample, Euler
    # dt = 0.01 with all three starts together until every velocity component stayed below
    # 0.1 for 4 steps, drop the last point, DTW against the whole subsampled demo
    p, test = _Toward(), lasa("Line")[4:7]
    sub = [d.x[::2] for d in test]
    x = np.array([s[19] for s in sub])
    traj, vel, i = [x], [], 1
    while True:
        v = -1.5 * traj[-1]
        vel.append(v)
        traj.append(traj[-1] + 0.01 * v)
        if i > 3 and (all(np.all(np.abs(w) < 0.1) for w in vel[-4:]) or i > 2998):
            break
        i += 1
    sim = np.array(traj[:-1])
    # closed form of the Euler iterates
    np.testing.assert_allclose(sim, x[None] * (1 - 0.015) ** np.arange(len(sim))[:, None, None], rtol=1e-9)
    expected = np.mean([_naive_dtw(sim[:, n], s) for n, s in enumerate(sub)])
    assert dtwd_published(p, test) == pytest.approx(expected, rel=1e-12)
    np.testing.assert_allclose(simulate_until_still(p, x), sim)
