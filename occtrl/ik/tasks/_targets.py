"""Reading targets given by users (pinocchio.SE3, 4x4 matrices, positions, rotations)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from ..._validation import as_array
from ...exceptions import InputError


def as_position(value: Any, name: str) -> np.ndarray:
    """A finite (3,) position in metres (copied), within 1e150 m of the origin (its squared
    norm, an error, stays finite)."""
    if type(value) is np.ndarray and value.shape == (3,) and value.dtype == np.float64:  # the per-step case
        if not math.isfinite(value @ value):  # NaN, inf and |p| > 1e154 in one reduction
            raise InputError(f"{name}: target position has non-finite or out-of-range entries {value}")
        return value.copy()
    p = as_array(value, f"{name}: target position")  # names non-numeric, ragged and complex input
    p = p.reshape(-1) if p.ndim else p  # (a (3, 1) column too)
    if p.shape != (3,):
        raise InputError(f"{name}: expected a (3,) target position, got shape {p.shape}")
    if not math.isfinite(p @ p):
        raise InputError(f"{name}: target position has non-finite or out-of-range entries {p}")
    return p


def as_rotation(value: Any, name: str) -> np.ndarray:
    """A finite (3, 3) rotation matrix (copied, checked orthonormal)."""
    R = np.array(value, dtype=float)
    if R.shape != (3, 3):
        raise InputError(f"{name}: expected a (3, 3) rotation, got shape {R.shape}")
    if not np.all(np.isfinite(R)):
        raise InputError(f"{name}: target rotation has non-finite entries")
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        raise InputError(f"{name}: target rotation is not a rotation matrix")
    return R


def split_target(value: Any, name: str) -> tuple[np.ndarray | None, np.ndarray | None]:
    """(position or None, rotation or None) from an SE3, a (4, 4) pose or a (3,) position."""
    if type(value) is np.ndarray and value.shape == (3,):
        return as_position(value, name), None
    if isinstance(value, pin.SE3):
        return as_position(value.translation, name), as_rotation(value.rotation, name)
    try:
        shape = np.shape(value)
    except ValueError:  # ragged nested lists
        shape = None
    if shape == (4, 4):
        M = np.asarray(value, dtype=float)
        return as_position(M[:3, 3], name), as_rotation(M[:3, :3], name)
    if shape == (3,):
        return as_position(value, name), None
    if shape == (3, 3):
        return None, as_rotation(value, name)
    raise InputError(f"{name}: target must be a pinocchio.SE3, a (4, 4) pose, a (3,) position "
                     f"or a (3, 3) rotation; got shape {shape}")
