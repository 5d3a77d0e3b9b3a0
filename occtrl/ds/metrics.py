"""Metrics of the LASA benchmark for autonomous dynamical systems.

The definitions follow the field's usage (Khansari-Zadeh & Billard 2011/2014, Figueroa &
Billard 2018): velocity RMSE and cosine error on the demonstrations' points, dynamic time
warping (DTW) and swept error area (SEA) between reproductions and demonstrations, and the
fraction of rollouts that reach the target.
"""

from __future__ import annotations

import numpy as np

from .._validation import check_count, check_magnitude, check_real, finite_array
from ..exceptions import InputError


def _pair(a: np.ndarray, b: np.ndarray, name_a: str, name_b: str, same_length: bool = True) -> tuple[np.ndarray, np.ndarray]:
    a = finite_array(a, name_a, ndim=2)
    b = finite_array(b, name_b, ndim=2)
    for arr, name in ((a, name_a), (b, name_b)):
        if arr.shape[0] == 0:
            raise InputError(f"{name}: expected at least one sample, got shape {arr.shape}")
        check_magnitude(arr, name)  # distances are square roots of squares
    if a.shape[1] != b.shape[1]:
        raise InputError(f"{name_a} has dimension {a.shape[1]}, {name_b} has {b.shape[1]}")
    if same_length and a.shape[0] != b.shape[0]:
        raise InputError(f"{name_a} has {a.shape[0]} samples, {name_b} has {b.shape[0]}")
    return a, b


def velocity_rmse(pred: np.ndarray, true: np.ndarray) -> float:
    """Mean over points of ``sqrt(mean over dimensions of squared error)``.

    Args:
        pred: predicted velocities ``f(x_n)``, shape (N, D).
        true: demonstrated velocities, shape (N, D).

    Returns:
        The error in velocity units (e.g. mm/s).
    """
    p, t = _pair(pred, true, "pred", "true")
    return float(np.mean(np.sqrt(np.mean((p - t) ** 2, axis=1))))


def cosine_error(pred: np.ndarray, true: np.ndarray, eps: float = 1e-12, zero: str = "orthogonal") -> float:
    """``mean_n |1 - f_n . xdot_n / (|f_n| |xdot_n|)|`` (0 = same directions, up to 2).

    Args:
        pred: predicted velocities, shape (N, D).
        true: demonstrated velocities, shape (N, D).
        eps: added to the norms' product.
        zero: a zero velocity (either one) counts as "orthogonal" (error 1) or, as ds-opt's
            ``edot_error`` does with its NaN, as "agreeing" (error 0).
    """
    if zero not in ("orthogonal", "agreeing"):
        raise InputError(f"zero must be 'orthogonal' or 'agreeing', got {zero!r}")
    p, t = _pair(pred, true, "pred", "true")
    norms = np.linalg.norm(p, axis=1) * np.linalg.norm(t, axis=1)
    err = np.abs(1.0 - np.einsum("nd,nd->n", p, t) / (norms + eps))
    if zero == "agreeing":
        err = np.where(norms > 0, err, 0.0)
    return float(np.mean(err))


def dtw(a: np.ndarray, b: np.ndarray) -> float:
    """Dynamic time warping distance: the minimal sum of Euclidean distances along a
    monotone alignment of ``a`` (n, D) and ``b`` (m, D).

    The dynamic program ``C[i, j] = d(a_i, b_j) + min(C[i-1, j], C[i, j-1], C[i-1, j-1])``
    is evaluated one anti-diagonal ``i + j = const`` at a time: the cells of a diagonal only
    depend on the two previous diagonals, so each is one vectorized step (n + m - 1 steps
    instead of n m scalar ones).
    """
    a, b = _pair(a, b, "a", "b", same_length=False)
    n, m = a.shape[0], b.shape[0]
    cost = np.sqrt(np.maximum(((a[:, None, :] - b[None, :, :]) ** 2).sum(-1), 0.0))
    # diag[i + 1] holds C[i, d - i]; index 0 is the virtual row i = -1
    prev2 = np.full(n + 1, np.inf)
    prev2[0] = 0.0  # C[-1, -1] = 0 starts the recursion
    prev = np.full(n + 1, np.inf)
    for d in range(n + m - 1):
        i = np.arange(max(0, d - m + 1), min(n - 1, d) + 1)
        cur = np.full(n + 1, np.inf)
        cur[i + 1] = cost[i, d - i] + np.minimum(np.minimum(prev[i], prev[i + 1]), prev2[i])
        prev2, prev = prev, cur
    return float(prev[n])


def _triangle_areas(p1: np.ndarray, p2: np.ndarray, p3: np.ndarray) -> np.ndarray:
    u, v = p2 - p1, p3 - p1
    uu, vv, uv = (u * u).sum(-1), (v * v).sum(-1), (u * v).sum(-1)
    return 0.5 * np.sqrt(np.maximum(uu * vv - uv * uv, 0.0))  # |u x v| / 2 in any dimension


def swept_error_area(a: np.ndarray, b: np.ndarray) -> float:
    """Swept error area between two trajectories sampled at the same times, shape (T, D):
    the sum over steps of the areas of the quadrilaterals ``(a_t, a_t+1, b_t+1, b_t)``,
    each split into two triangles (in state units squared, e.g. mm^2)."""
    a, b = _pair(a, b, "a", "b")
    areas = _triangle_areas(a[:-1], a[1:], b[1:]) + _triangle_areas(a[:-1], b[1:], b[:-1])
    return float(areas.sum())


def perturbed_starts(
    starts: np.ndarray, n: int, low: float, high: float, scale: float, seed: int | None = 0
) -> np.ndarray:
    """``n`` starts around ``starts`` (M, D) (cycled), each offset in a uniformly random
    direction by a distance uniform in ``[low, high] * scale`` (e.g. scale = bbox diagonal).

    Returns:
        Starts, shape (n, D).
    """
    s = finite_array(starts, "starts", ndim=2)
    if s.shape[0] == 0:
        raise InputError("perturbed_starts: starts: expected at least one start, got shape (0, D)")
    n, scale = check_count(n, "perturbed_starts: n"), check_real(scale, "perturbed_starts: scale")
    low, high = check_real(low, "perturbed_starts: low"), check_real(high, "perturbed_starts: high")
    if not low <= high:
        raise InputError(f"perturbed_starts: need 0 <= low <= high, got {low}, {high}")
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((n, s.shape[1]))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    r = rng.uniform(low, high, n) * scale
    return s[np.arange(n) % s.shape[0]] + r[:, None] * u


def convergence_fraction(final: np.ndarray, target: np.ndarray, tol: float = 1.0) -> float:
    """Fraction of final states (N, D) within ``tol`` of ``target`` (D,)."""
    f = finite_array(final, "final", ndim=2) if np.all(np.isfinite(final)) else np.asarray(final, float)
    d = np.linalg.norm(f - np.asarray(target, float), axis=1)
    return float(np.mean(np.where(np.isfinite(d), d, np.inf) < tol))
