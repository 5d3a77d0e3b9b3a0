import numpy as np

from occtrl.models.phase_stopping import phase_stop_rollout
from occtrl.models.spring_damper import rollout

KP, KV, ALPHA, H = 156.25, 25.0, np.log(100.0), 1.0 / 59
T, D = 60, 2
G = np.array([1.0, -0.5])


def _drive(s: float) -> np.ndarray:
    """An input ``kp g + a f(s)`` smooth in the phase."""
    return KP * G + np.array([3.0, -2.0]) * np.sin(4.0 * s) * s


def _filtered(h: float, c: float, coupling: np.ndarray, x0: np.ndarray, v0: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The same system on a fixed step ``h / c``, by the vectorized filter (a second algorithm)."""
    s = np.exp(-ALPHA * (h / c) * np.arange(T))
    u = np.stack([_drive(sk) for sk in s]) + coupling
    x, v = rollout(KP, KV, h / c, u, x0, v0)
    return x, v, s


def test_without_lag_it_is_the_filtered_rollout():
    rng = np.random.default_rng(0)
    coupling = 0.5 * rng.standard_normal((T, D))
    x0, v0 = np.array([0.2, 0.1]), np.array([-0.3, 0.4])
    x, v, s, slow = phase_stop_rollout(KP, KV, ALPHA, H, x0, v0, _drive, coupling, lambda k, xk: xk, gain=10.0)
    xr, vr, sr = _filtered(H, 1.0, coupling, x0, v0)
    np.testing.assert_allclose(x, xr, rtol=0, atol=1e-12 * np.abs(xr).max())
    np.testing.assert_allclose(v, vr, rtol=0, atol=1e-12 * np.abs(vr).max())
    np.testing.assert_allclose(s, sr, rtol=1e-13)
    np.testing.assert_array_equal(slow, 1.0)


def test_a_constant_lag_slows_the_whole_system_by_one_factor():
    lag = np.array([0.03, -0.04])  # |lag|^2 = 2.5e-3
    gain = 400.0
    c = 1.0 + gain * float(lag @ lag)  # = 2: the movement takes twice as long
    x0, v0 = np.zeros(D), np.zeros(D)
    zero = np.zeros((T, D))
    x, v, s, slow = phase_stop_rollout(KP, KV, ALPHA, H, x0, v0, _drive, zero, lambda k, xk: xk + lag, gain=gain)
    np.testing.assert_allclose(slow, c, rtol=1e-14)
    np.testing.assert_allclose(s, np.exp(-ALPHA * H * np.arange(T) / c), rtol=1e-12)
    xr, vr, _ = _filtered(H, c, zero, x0, v0)
    np.testing.assert_allclose(x, xr, rtol=0, atol=1e-12 * np.abs(xr).max())
    np.testing.assert_allclose(v, vr, rtol=0, atol=1e-12 * np.abs(vr).max())


def test_the_caller_state_is_not_modified():
    x0, v0 = np.array([0.2, 0.1]), np.array([-0.3, 0.4])
    coupling = np.ones((T, D))
    seen = []

    def disturbance(k: int, xk: np.ndarray) -> np.ndarray:
        xk += 1.0  # a callback writing into its argument must not change the rollout
        seen.append(k)
        return xk - 1.0

    args = (KP, KV, ALPHA, H, x0, v0, _drive, coupling)
    x, *_ = phase_stop_rollout(*args, disturbance, gain=5.0)
    x_ref, *_ = phase_stop_rollout(*args, lambda k, xk: xk, gain=5.0)
    np.testing.assert_array_equal(x, x_ref)
    assert seen == list(range(T - 1))
    np.testing.assert_array_equal(x0, [0.2, 0.1])
    np.testing.assert_array_equal(coupling, 1.0)
