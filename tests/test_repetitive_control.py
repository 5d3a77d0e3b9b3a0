import numpy as np

from occtrl.refine.repetitive_control import RepetitiveController


def test_cancels_a_periodic_disturbance_on_a_linear_plant():
    # x+ = 0.7 x + u + d(t), y = x; d periodic with N = 25 steps
    N, periods = 25, 40
    d = 0.5 * np.sin(2 * np.pi * np.arange(N) / N)
    # the error observed after step t is caused by the command of step t: shift 0
    rc = RepetitiveController(N, 1, gain=0.2, shift=0)  # |1 - L G(e^jw)| < 1 at every frequency
    x, err = 0.0, []
    for t in range(N * periods):
        u = rc.command()[0]
        x = 0.7 * x + u + d[t % N]
        e = np.array([0.0 - x])  # regulate to zero
        rc.observe(e)
        err.append(e[0])
    per = np.sqrt(np.mean(np.reshape(err, (periods, N)) ** 2, axis=1))
    assert per[-1] < 1e-3 * per[0]
    assert np.all(np.diff(per[1:]) < 1e-12)
