import numpy as np
import pytest

from occtrl.ds.metrics import convergence_fraction, cosine_error, dtw, perturbed_starts, swept_error_area, velocity_rmse
from occtrl.exceptions import InputError


def naive_dtw(a, b):
    n, m = len(a), len(b)
    C = np.full((n + 1, m + 1), np.inf)
    C[0, 0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            C[i, j] = np.linalg.norm(a[i - 1] - b[j - 1]) + min(C[i - 1, j], C[i, j - 1], C[i - 1, j - 1])
    return C[n, m]


@pytest.mark.parametrize("n,m,D", [(1, 1, 2), (1, 7, 2), (9, 4, 2), (13, 13, 3), (30, 17, 1), (5, 40, 2)])
def test_dtw_matches_naive_program(n, m, D):
    rng = np.random.default_rng(n * 100 + m)
    a, b = rng.normal(size=(n, D)), rng.normal(size=(m, D))
    assert dtw(a, b) == pytest.approx(naive_dtw(a, b), rel=1e-12)
    assert dtw(b, a) == pytest.approx(naive_dtw(a, b), rel=1e-12)


def test_dtw_of_identical_and_time_warped_curves_is_zero():
    t = np.linspace(0, 1, 50)
    a = np.column_stack([t, t**2])
    b = np.repeat(a, 2, axis=0)  # each sample twice: a pure time warp
    assert dtw(a, a) == 0.0
    assert dtw(a, b) == pytest.approx(0.0, abs=1e-14)


def test_velocity_rmse_and_cosine_error_closed_form():
    true = np.array([[1.0, 0.0], [0.0, 2.0]])
    pred = np.array([[1.0, 2.0], [0.0, -2.0]])
    # per point sqrt(mean sq): sqrt(4/2), sqrt(16/2)
    assert velocity_rmse(pred, true) == pytest.approx((np.sqrt(2) + np.sqrt(8)) / 2)
    # cosines: 1/sqrt(5) and -1
    assert cosine_error(pred, true) == pytest.approx((1 - 1 / np.sqrt(5) + 2) / 2)


def test_swept_error_area_of_parallel_segments_is_rectangle():
    t = np.linspace(0, 3, 31)
    a = np.column_stack([t, np.zeros_like(t)])
    b = np.column_stack([t, 2 * np.ones_like(t)])
    assert swept_error_area(a, b) == pytest.approx(6.0)
    assert swept_error_area(a, a) == 0.0


def test_perturbed_starts_distances_and_convergence_fraction():
    s = np.array([[0.0, 0.0], [10.0, 0.0]])
    p = perturbed_starts(s, 12, 0.01, 0.02, 100.0, seed=3)
    d = np.linalg.norm(p - s[np.arange(12) % 2], axis=1)
    assert p.shape == (12, 2) and (d >= 1.0 - 1e-12).all() and (d <= 2.0 + 1e-12).all()
    assert convergence_fraction(np.array([[0.5, 0], [2.0, 0], [np.nan, 0]]), np.zeros(2)) == pytest.approx(1 / 3)


def test_metrics_reject_bad_shapes_and_nan():
    with pytest.raises(InputError, match="samples"):
        velocity_rmse(np.zeros((3, 2)), np.zeros((4, 2)))
    with pytest.raises(InputError, match="non-finite"):
        dtw(np.array([[0.0, np.nan]]), np.zeros((2, 2)))


def test_empty_and_overflowing_curves_are_named():
    # issue 15 (catalogue): dtw of an empty curve returned inf, curves at 1e160 inf/NaN
    a = np.column_stack([np.linspace(0, 1, 5), np.zeros(5)])
    for bad in (np.empty((0, 2)), a * 1e160):
        with pytest.raises(InputError, match="b"):
            dtw(a, bad)
        with pytest.raises(InputError, match="a"):
            swept_error_area(bad, a) if len(bad) else dtw(bad, a)


def test_perturbed_starts_checks_its_inputs():
    # issue 15 (catalogue): n=None/2.5 reached numpy's random (raw TypeError), scale=NaN
    # returned NaN starts, no starts an IndexError
    s = np.zeros((2, 2))
    out = perturbed_starts(s, 4, 0.1, 0.3, 2.0)
    r = np.linalg.norm(out - s[[0, 1, 0, 1]], axis=1)
    assert out.shape == (4, 2) and np.all((r >= 0.2 - 1e-12) & (r <= 0.6 + 1e-12))
    for kw, match in ((dict(n=None), "n"), (dict(n=2.5), "n"), (dict(n=10**9), "n"), (dict(scale=np.nan), "scale"),
                      (dict(scale="abc"), "scale"), (dict(starts=np.empty((0, 2))), "starts")):
        args = {"starts": s, "n": 4, "low": 0.1, "high": 0.3, "scale": 1.0, **kw}
        with pytest.raises(InputError, match=match):
            perturbed_starts(**args)
