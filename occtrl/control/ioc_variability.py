"""Minimal-intervention precisions from the demonstrations' variability (method a of :mod:`occtrl.control.ioc`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..exceptions import InputError
from ..reference import DEFAULT_REG, covariance_to_precision
from ._ioc_inputs import check_demos, check_segments
from .ioc_kkt import kkt_residual
from .ioc_result import IOCResult
from .system import LinearSystem


def ioc_variability(
    X: Any,
    segments: Any = None,
    reg: float = DEFAULT_REG,
    per_step: bool = False,
    system: LinearSystem | None = None,
    R: Any = None,
) -> IOCResult:
    """Minimal-intervention precisions from the demonstrations' variability (method a).

    The target is the mean over demos at each step; the precision is the inverse of the
    covariance of the demos around it, pooled over the steps of a segment (or per step
    with ``per_step=True``, where ``Q`` has one entry per step and ``segments = arange(T)``).

    Args:
        X: demonstrations (M, T, n) (or a list of (T, n)); M >= 2.
        segments: labels per step (T,), -1 for free steps; default one segment.
        reg: added to the covariances before inversion, in squared units of ``X``.
        per_step: one precision per step instead of per segment.
        system, R: optional; with them ``kkt_residual`` tells how far the demos are from
            optimal for these weights.
    """
    X = check_demos(X)
    M, T, n = X.shape
    if M < 2:
        raise InputError("ioc_variability: need at least 2 demonstrations to estimate a variability")
    seg = np.arange(T) if per_step else check_segments(segments, T)
    mu = X.mean(axis=0)
    D = X - mu
    S = int(seg.max()) + 1
    cov = np.empty((S, n, n))
    for s in range(S):
        d = D[:, seg == s].reshape(-1, n)
        cov[s] = d.T @ d / max(d.shape[0] - (seg == s).sum(), 1)  # one mean per step estimated
    Q = covariance_to_precision(cov, reg)
    res = IOCResult(Q, None, mu, seg, float("nan"), float("nan"), "variability", {"cov": cov})
    if system is not None:
        from .lqt import control_weights

        Rm = control_weights(1.0 if R is None else R, system.m, T)
        res.R = Rm
        res.kkt_residual = kkt_residual(system, X, res.Q_t, mu, Rm)
    return res
