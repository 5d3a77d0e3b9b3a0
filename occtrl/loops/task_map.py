"""Where a controller's coordinates sit in the robot's task space (e.g. handwriting in a plane)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validation import finite_array
from ..exceptions import InputError


class TaskMap:
    """The similarity ``y = origin + scale * E x`` from controller coordinates ``x`` (d,) to
    task coordinates ``y`` (D,), ``E`` (D, d) with orthonormal columns (``Eᵀ E = I``).

    Velocities and accelerations map by ``scale * E``; gains, which relate a task quantity
    to another of the same units, by ``E K Eᵀ`` (the scale cancels); the task directions
    the controller does not cover are ``N`` (D, D - d), the orthonormal complement.

    Args:
        origin: (D,) where the controller's origin sits, task units (m).
        basis: ``E`` (D, d), orthonormal columns (checked to 1e-9).
        scale: task units per controller unit (> 0), e.g. metres per millimetre of handwriting.

    Example: handwriting (mm) in the vertical plane in front of a robot, ``x1 -> -y``,
    ``x2 -> +z``: ``TaskMap(centre, [[0, 0], [-1, 0], [0, 1]], 0.3 / 50)``.
    """

    def __init__(self, origin: Any, basis: Any, scale: float = 1.0) -> None:
        o = finite_array(origin, "TaskMap origin").reshape(-1)
        E = finite_array(basis, "TaskMap basis")
        if E.ndim != 2 or E.shape[0] != o.size or E.shape[1] > E.shape[0]:
            raise InputError(f"TaskMap basis: expected ({o.size}, d) with d <= {o.size}, got shape {E.shape}")
        if np.abs(E.T @ E - np.eye(E.shape[1])).max() > 1e-9:
            raise InputError("TaskMap basis: the columns are not orthonormal")
        if not (np.isfinite(scale) and scale > 0):
            raise InputError(f"TaskMap scale: expected a positive number, got {scale!r}")
        self.origin, self.basis, self.scale = o, E, float(scale)
        U = np.linalg.svd(E, full_matrices=True)[0]
        self.complement = U[:, E.shape[1] :].copy()
        for a in (self.origin, self.basis, self.complement):
            a.setflags(write=False)

    @classmethod
    def identity(cls, dim: int) -> TaskMap:
        """Controller and task coordinates are the same (d = D = ``dim``)."""
        return cls(np.zeros(dim), np.eye(dim))

    @property
    def dim(self) -> int:
        """Controller dimension d."""
        return int(self.basis.shape[1])

    @property
    def task_dim(self) -> int:
        """Task dimension D."""
        return int(self.basis.shape[0])

    def position(self, x: np.ndarray) -> np.ndarray:
        """Task positions (..., D) of controller positions (..., d)."""
        return self.origin + self.scale * (np.asarray(x, float) @ self.basis.T)

    def vector(self, x: np.ndarray) -> np.ndarray:
        """Task velocities or accelerations (..., D) of controller ones (..., d)."""
        return self.scale * (np.asarray(x, float) @ self.basis.T)

    def gain(self, K: np.ndarray) -> np.ndarray:
        """Task gains ``E K Eᵀ`` (..., D, D) of controller gains (..., d, d)."""
        return self.basis @ np.asarray(K, float) @ self.basis.T

    def inverse_position(self, y: np.ndarray) -> np.ndarray:
        """Controller positions (..., d) of task positions (..., D) (their projection)."""
        return ((np.asarray(y, float) - self.origin) @ self.basis) / self.scale

    def inverse_vector(self, y: np.ndarray) -> np.ndarray:
        """Controller velocities or accelerations (..., d) of task ones (..., D)."""
        return (np.asarray(y, float) @ self.basis) / self.scale

    def __repr__(self) -> str:
        return f"TaskMap(d={self.dim} -> D={self.task_dim}, scale={self.scale:g})"
