"""optimize() and the LASA benchmark on a Dask LocalCluster (issue 15 item 19): processes on
loopback only, two single-threaded workers, the same results as the process pool."""

import concurrent.futures as cf

import numpy as np
import pytest

distributed = pytest.importorskip("distributed")

from occtrl.ds.benchmark import run_benchmark  # noqa: E402
from occtrl.refine import PIBB, ViapointTask, optimize  # noqa: E402


@pytest.fixture(scope="module")
def client():
    # loopback only, no dashboard: nothing listens beyond 127.0.0.1
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None,
                                  silence_logs=40) as cluster, distributed.Client(cluster) as c:
        c.run(lambda: [__import__(m) for m in ("occtrl.refine", "occtrl.ds.benchmark")])  # each worker imports once, in parallel
        yield c


def test_cluster_listens_on_loopback_only(client):
    addr = client.scheduler.address
    assert addr.startswith("tcp://127.0.0.1:")
    assert all(w.startswith("tcp://127.0.0.1:") for w in client.scheduler_info()["workers"])


def test_optimize_on_dask_equals_the_process_pool(client):
    task = ViapointTask(1)
    on_dask = PIBB(np.zeros(10), 1000.0, random_state=0)
    on_pool = PIBB(np.zeros(10), 1000.0, random_state=0)
    rd = optimize(on_dask, task, 2, executor=client.get_executor(), progress=False)
    with cf.ProcessPoolExecutor(2) as pool:
        rp = optimize(on_pool, task, 2, executor=pool, progress=False)
    np.testing.assert_array_equal(on_dask.mean, on_pool.mean)
    np.testing.assert_array_equal(rd.cost_of_mean, rp.cost_of_mean)
    assert rd.rollouts == rp.rollouts and not rd.failures


def test_lasa_benchmark_on_dask_equals_the_process_pool(client):
    kw = dict(params={"diffeo": {"n_iter": 20, "n_points": 50}, "gmr_ds": {"n_components": 4}}, horizon=2.0, progress=False)
    shapes, methods = ["Line"], ["diffeo", "gmr_ds"]
    on_dask = run_benchmark(shapes, methods, executor=client.get_executor(), **kw)
    with cf.ProcessPoolExecutor(2) as pool:
        on_pool = run_benchmark(shapes, methods, executor=pool, **kw)
    assert [(r["shape"], r["method"]) for r in on_dask] == [(r["shape"], r["method"]) for r in on_pool]
    for a, b in zip(on_dask, on_pool):
        assert "error" not in a, a
        for k in ("rmse", "cos", "dtw", "dtw_pub", "sea", "conv", "conv_demo"):
            assert a[k] == b[k], (a["shape"], a["method"], k)
