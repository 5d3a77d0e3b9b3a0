"""Phase stopping of a DMP: the phase slows down while the robot lags behind.

With ``x_actual`` the position the robot really has at step k and ``x_k`` the DMP's, the
whole transformation system (eq. 11) runs on the slowed time ``tau_eff = tau c_k``,
``c_k = 1 + gain |x_actual - x_k|^2``: the phase ``tau_eff s' = -alpha s`` and the
spring-damper advance by ``h / c_k`` of normalized time over step k. The phase then
depends on the state, so this is the one sequential rollout of :class:`~occtrl.models.DMP`
(the others are vectorized over steps); each step is the exact first-order-hold
discretization of the spring-damper (:func:`~occtrl.models.spring_damper.discretize`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .spring_damper import discretize


def phase_stop_rollout(
    stiffness: float,
    damping: float,
    alpha: float,
    h: float,
    x0: np.ndarray,
    v0: np.ndarray,
    drive: Callable[[float], np.ndarray],
    coupling: np.ndarray,
    disturbance: Callable[[int, np.ndarray], np.ndarray],
    gain: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Integrate ``x'' = kp (.) - kv x' + u`` with the phase slowed by the tracking error.

    Args:
        stiffness, damping: ``kp`` and ``kv`` of the transformation system (normalized time).
        alpha: phase decay.
        h: nominal step in normalized time.
        x0, v0: initial position and velocity (D,) (velocity in normalized time).
        drive: ``drive(s) -> kp g + a f(s)`` (D,), the input at phase ``s`` without coupling.
        coupling: coupling term per step (T, D), added to the input; T is the horizon.
        disturbance: ``disturbance(k, x_k) -> x_actual`` (D,), given a copy of ``x_k``.
        gain: phase-stopping gain in 1/units^2.

    Returns:
        positions (T, D), velocities (T, D) in nominal (phase) time, phases (T,) and the
        slow-down factors ``c_k`` (T,) (the last one repeated).
    """
    T, D = coupling.shape
    x, v, s, slow = np.empty((T, D)), np.empty((T, D)), np.empty(T), np.ones(T)
    x[0], v[0], s[0] = x0, v0, 1.0
    uk = drive(1.0) + coupling[0]
    for k in range(T - 1):  # the phase depends on the state: sequential
        err = np.asarray(disturbance(k, x[k].copy()), dtype=float) - x[k]
        c = 1.0 + gain * float(err @ err)
        slow[k] = c
        he = h / c  # tau_eff = c tau: the whole system runs slower
        s[k + 1] = s[k] * np.exp(-alpha * he)
        un = drive(s[k + 1]) + coupling[k + 1]
        Ad, B0, B1 = discretize(stiffness, damping, float(he))
        x[k + 1] = Ad[0, 0] * x[k] + Ad[0, 1] * v[k] + B0[0] * uk + B1[0] * un
        v[k + 1] = Ad[1, 0] * x[k] + Ad[1, 1] * v[k] + B0[1] * uk + B1[1] * un
        uk = un
    slow[-1] = slow[-2]
    return x, v, s, slow
