"""Exact discrete-time rollout of the DMP transformation system (eq. 11), shared by
:class:`~occtrl.models.DMP` and :class:`~occtrl.models.PeriodicDMP`.

Per dimension, in the DMP's normalized time (time divided by ``tau``):
``x'' = -kp x - kv x' + u`` with ``u = kp g + f`` the attractor plus the forcing term.
The 2x2 system is discretized exactly for an input that is linear between samples
(first-order hold), through one matrix exponential, so there is no integration error
beyond the interpolation of the forcing term and no stability limit on the step.

The rollout is linear, so it is run as a second-order linear filter
(``scipy.signal.lfilter``) over all samples and dimensions at once: by Cayley-Hamilton,
``s_{k+2} - t s_{k+1} + d s_k = (Ad - t I) b_k + b_{k+1}`` with ``t = tr Ad``,
``d = det Ad`` and ``b_k`` the input contribution of step k.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np


def _expm(M: np.ndarray) -> np.ndarray:
    """Matrix exponential of a small matrix: scaling and squaring with an 18-term Taylor
    series (error below 1e-16 once the norm is scaled under 1/2). scipy's Pade-based expm
    takes milliseconds on these 4x4 matrices, too slow for the phase-stopping loop."""
    norm = np.abs(M).sum(axis=0).max()
    sq = max(0, int(np.ceil(np.log2(norm))) + 1) if norm > 0.5 else 0
    A = M / 2.0**sq
    E = np.eye(M.shape[0])
    term = np.eye(M.shape[0])
    for j in range(1, 19):
        term = term @ A / j
        E = E + term
    for _ in range(sq):
        E = E @ E
    return E


@lru_cache(maxsize=256)
def discretize(kp: float, kv: float, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact first-order-hold discretization of ``x'' = -kp x - kv x' + u`` over a step h.

    Returns:
        ``(Ad (2, 2), B0 (2,), B1 (2,))`` with ``s_{k+1} = Ad s_k + B0 u_k + B1 u_{k+1}``,
        ``s = [x, x']``.
    """
    A = np.array([[0.0, 1.0], [-kp, -kv]])
    M = np.zeros((4, 4))
    M[:2, :2] = A * h
    M[:2, 2] = [0.0, h]  # B h
    M[2, 3] = 1.0
    E = _expm(M)
    Ad, G1, G2 = E[:2, :2], E[:2, 2], E[:2, 3]
    # u(t) = u_k + (u_{k+1} - u_k) t / h  ->  s_{k+1} = Ad s_k + G1 u_k + G2 (u_{k+1} - u_k)
    for arr in (Ad, G1, G2):
        arr.setflags(write=False)
    return Ad, G1 - G2, G2


def rollout(kp: float, kv: float, h: float, u: np.ndarray, x0: np.ndarray, v0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities of the spring-damper driven by ``u``, all columns at once.

    Args:
        kp, kv: stiffness and damping (normalized time units).
        h: step in normalized time.
        u: inputs at the T samples, shape (T, C) (C independent channels, e.g. dimensions
            times rollouts).
        x0, v0: initial positions and velocities (normalized time), shape (C,).

    Returns:
        ``(x (T, C), v (T, C))``.
    """
    from scipy.signal import lfilter  # scipy.signal takes ~1 s to import: not with occtrl.models

    Ad, B0, B1 = discretize(float(kp), float(kv), float(h))
    T = u.shape[0]
    x = np.empty_like(u)
    v = np.empty_like(u)
    x[0], v[0] = x0, v0
    if T == 1:
        return x, v
    s1 = Ad @ np.stack([x0, v0]) + B0[:, None] * u[0] + B1[:, None] * u[1]
    x[1], v[1] = s1
    if T == 2:
        return x, v
    tr, det = Ad[0, 0] + Ad[1, 1], Ad[0, 0] * Ad[1, 1] - Ad[0, 1] * Ad[1, 0]
    # (Ad - t I) b_k + b_{k+1} = c0 u_k + c1 u_{k+1} + c2 u_{k+2}: an FIR part on the inputs
    N = Ad - tr * np.eye(2)
    c0, c1, c2 = N @ B0, N @ B1 + B0, B1
    a = np.array([1.0, -tr, det])
    for i, (out, y0, y1) in enumerate(((x, x0, s1[0]), (v, v0, s1[1]))):
        r = c0[i] * u[:-2]
        r += c1[i] * u[1:-1]
        r += c2[i] * u[2:]
        # transposed direct form II state holding the past outputs y_1, y_0
        zi = np.stack([tr * y1 - det * y0, -det * y1])
        out[2:] = lfilter([1.0], a, r, axis=0, zi=zi)[0]
    return x, v
