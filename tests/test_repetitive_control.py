import numpy as np
import pytest

from occtrl.refine.repetitive_control import RepetitiveController

N = 25
D = 0.5 * np.sin(2 * np.pi * np.arange(N) / N)


def _run(gain, periods, forgetting=1.0):
    # x+ = 0.7 x + u + d(t), y = x, regulated to 0; d periodic with N = 25 steps
    rc = RepetitiveController(N, 1, gain=gain, shift=0, forgetting=forgetting)  # error after step t: shift 0
    x, err = 0.0, []
    for t in range(N * periods):
        u = rc.command()[0]
        x = 0.7 * x + u + D[t % N]
        rc.observe(np.array([-x]))
        err.append(-x)
    return rc, np.sqrt(np.mean(np.reshape(err, (periods, N)) ** 2, axis=1))


def _decay_per_period(gain, forgetting=1.0):
    """Closed loop of the deviations from the periodic steady state: du(t) = kf du(t - N) -
    L dx(t - N + 1), dx(t + 1) = 0.7 dx(t) + du(t), i.e. (z - 0.7)(z^N - kf) + L z = 0; the
    error changes per period by max |root|^N (the dominant roots are a complex pair: the
    per-period ratio oscillates around it, its geometric mean converges)."""
    c = np.zeros(N + 2)
    c[0], c[1], c[N], c[N + 1] = 1.0, -0.7, -forgetting + gain, 0.7 * forgetting
    return float(np.abs(np.roots(c)).max() ** N)


def test_converges_to_the_periodic_fixed_point_at_the_predicted_rate():
    rc, per = _run(0.2, 200)
    # fixed point: x = 0 needs u = -d at every phase (closed form)
    np.testing.assert_allclose(rc.memory[:, 0], -D, atol=1e-9)
    assert per[-1] < 1e-9 * per[0]
    ratio = (per[-1] / per[-41]) ** (1 / 40)
    rho = _decay_per_period(0.2)
    assert rho < 1 and ratio == pytest.approx(rho, rel=0.01)


def test_gain_past_the_stability_bound_diverges_as_predicted():
    rho = _decay_per_period(2.5)
    assert rho > 1
    _, per = _run(2.5, 120)
    assert per[-1] > 1e2 * per[0]
    assert (per[-1] / per[-41]) ** (1 / 40) == pytest.approx(rho, rel=0.01)


def test_forgetting_leaves_the_predicted_residual():
    # with k_f < 1 the fixed point is u = kf u - L x(+1) with x+ = 0.7 x + u + d: no longer
    # u = -d exactly; the steady-state command solves the periodic linear equations
    kf = 0.9
    rc, per = _run(0.2, 300, forgetting=kf)
    # periodic steady state: x_{k+1} = 0.7 x_k + u_k + d_k, u_k = kf u_k - 0.2 x_{k+1} (cyclic k)
    A = np.zeros((2 * N, 2 * N))
    b = np.zeros(2 * N)
    for k in range(N):
        k1 = (k + 1) % N
        A[k, k1], A[k, k], A[k, N + k] = 1.0, -0.7, -1.0  # x_{k+1} - 0.7 x_k - u_k = d_k
        b[k] = D[k]
        A[N + k, N + k], A[N + k, k1] = 1.0 - kf, 0.2  # (1 - kf) u_k + L x_{k+1} = 0
    u_ss = np.linalg.solve(A, b)[N:]
    np.testing.assert_allclose(rc.memory[:, 0], u_ss, atol=1e-8)
    assert per[-1] > 1e-3  # a residual error stays
