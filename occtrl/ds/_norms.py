"""Euclidean norms that neither overflow nor underflow (data at 1e160 or 1e-160 alike)."""

from __future__ import annotations

import numpy as np


def norms(x: np.ndarray, axis: int = -1) -> np.ndarray:
    """``|x|`` along ``axis``, computed as ``m |x / m|`` with ``m`` the largest magnitude."""
    x = np.asarray(x, dtype=float)
    m = np.abs(x).max(axis=axis, keepdims=True)
    safe = np.where(m > 0, m, 1.0)
    out = np.sqrt(((x / safe) ** 2).sum(axis=axis, keepdims=True)) * safe
    return np.squeeze(np.where(m > 0, out, 0.0), axis=axis)
