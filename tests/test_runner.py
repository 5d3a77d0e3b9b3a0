import concurrent.futures as cf

import numpy as np
import pytest

from occtrl.refine import PIBB, RolloutError, ViapointTask, optimize


def flaky(theta):
    if theta[0] > 1.0:
        raise RuntimeError("simulator crashed")
    if theta[1] > 1.0:
        return float("nan")
    return float((theta**2).sum())


class DiesAfter(cf.ThreadPoolExecutor):
    def __init__(self, n):
        super().__init__(max_workers=2)
        self.left = n

    def submit(self, *a, **k):
        self.left -= 1
        if self.left < 0:
            raise cf.BrokenExecutor("worker lost")
        return super().submit(*a, **k)


def test_process_pool_default_matches_serial():
    task = ViapointTask(1)
    a = PIBB(np.zeros(10), 1000.0, random_state=0)
    b = PIBB(np.zeros(10), 1000.0, random_state=0)
    ra = optimize(a, task, 3, progress=False)  # default: a process pool
    rb = optimize(b, task.cost, 3, vectorized=True, progress=False)
    np.testing.assert_allclose(a.mean, b.mean, rtol=1e-12)
    np.testing.assert_allclose(ra.cost_of_mean, rb.cost_of_mean, rtol=1e-12)


def test_failures_dropped_and_reported_with_any_executor():
    opt = PIBB(np.zeros(2), 1.0, n_samples=10, random_state=0)
    with cf.ThreadPoolExecutor(2) as ex, pytest.warns(RuntimeWarning):
        res = optimize(opt, flaky, 5, executor=ex, progress=False)
    assert res.failures and any("simulator crashed" in m for *_, m in res.failures)
    assert any(m == "non-finite cost" for *_, m in res.failures)
    assert np.all(np.isfinite(opt.mean))


def test_executor_failure_keeps_state_and_resumes():
    opt = PIBB(np.zeros(2), 1.0, n_samples=4, random_state=0)
    ex = DiesAfter(4 * 2 + 2 + 1)  # two full updates (+ mean evaluations), then dies
    with pytest.raises(RolloutError) as info:
        optimize(opt, lambda th: float((th**2).sum()), 5, executor=ex, progress=False)
    ex.shutdown()
    assert opt.n_updates == 2 and len(info.value.result.rollouts) == 2
    res = optimize(opt, lambda th: float((th**2).sum()), 3, executor="serial", progress=False, result=info.value.result)
    assert opt.n_updates == 5 and len(res.rollouts) == 5


def test_n_updates_is_checked_without_int():
    # issue 15 (catalogue): n_updates=None / inf reached int(), 10**30 a C ssize_t overflow
    import numpy as np

    from occtrl.exceptions import InputError
    from occtrl.refine import PIBB, optimize

    for n in (None, "abc", float("inf"), 2.5, 10**30, -1):
        with pytest.raises(InputError, match="n_updates"):
            optimize(PIBB(np.zeros(2), 0.5, n_samples=4, random_state=0), lambda th: float(th @ th), n, executor=None, progress=False)
