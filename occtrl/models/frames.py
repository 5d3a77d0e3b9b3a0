"""Task parameters: P coordinate systems ``(A_j, b_j)`` observing a demonstration (section 4.1).

A datapoint ``x`` (world) is seen in frame j as ``z_j = A_j^-1 (x - b_j)``; a Gaussian
``N(mu, Sigma)`` of frame j maps to the world as ``N(A_j mu + b_j, A_j Sigma A_j^T)``. The
world-frame model of a task-parameterized mixture is the product of its frames' world
Gaussians (:func:`product_of_frames`), shared by TP-GMM and TP-HSMM.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .._validation import as_array, finite_array
from ..exceptions import InputError
from .gaussian import gaussian_product
from .sequences import as_sequences

#: A frame's A is rejected as singular when its condition number exceeds this.
MAX_CONDITION = 1e12


class Frames:
    """P frames ``(A_j, b_j)``, constant or varying over T time steps.

    Args:
        A: linear parts, shape (P, D, D) (constant) or (T, P, D, D) (one per step).
        b: offsets, shape (P, D) or (T, P, D).
        names: optional names of the P frames (for messages and plots).
        demo: index of the demonstration these frames belong to (for messages).

    Raises:
        InputError: wrong shapes, non-finite values, or a singular ``A`` (the message names
            the frame, the demonstration and the step).
    """

    def __init__(
        self, A: Any, b: Any, names: Sequence[str] | None = None, demo: int | None = None
    ) -> None:
        where = "" if demo is None else f" of demo {demo}"
        A = as_array(A, f"Frames{where} A")
        b = as_array(b, f"Frames{where} b")
        if A.ndim not in (3, 4) or A.shape[-1] != A.shape[-2]:
            raise InputError(f"Frames{where}: A must be (P, D, D) or (T, P, D, D), got {A.shape}")
        if b.shape != A.shape[:-1]:
            raise InputError(f"Frames{where}: b must have shape {A.shape[:-1]} to match A {A.shape}, got {b.shape}")
        P = A.shape[-3]
        self.names = [str(n) for n in names] if names is not None else [f"frame {j}" for j in range(P)]
        if len(self.names) != P:
            raise InputError(f"Frames{where}: {len(self.names)} names for {P} frames")
        At = A if A.ndim == 4 else A[None]
        bt = b if b.ndim == 3 else b[None]
        for label, arr in (("A", At), ("b", bt)):
            bad = ~np.isfinite(arr.reshape(arr.shape[0], P, -1))
            if bad.any():
                t, j, _ = np.argwhere(bad)[0]
                step = f" at step {t}" if A.ndim == 4 else ""
                raise InputError(f"Frames: {label} of {self._name(j)}{where} is not finite{step}")
        s = np.linalg.svd(At, compute_uv=False)  # (T, P, D)
        with np.errstate(divide="ignore", invalid="ignore"):
            cond = np.where(s[..., -1] > 0, s[..., 0] / s[..., -1], np.inf)
        bad = np.argwhere(~(cond <= MAX_CONDITION))
        if bad.size:
            t, j = bad[0]
            step = f" at step {t}" if A.ndim == 4 else ""
            raise InputError(
                f"Frames: A of {self._name(j)}{where} is singular{step} (condition number "
                f"{cond[t, j]:.3g}; smallest singular value {s[t, j, -1]:.3g})"
            )
        self.A, self.b = A, b
        self.A.setflags(write=False)
        self.b.setflags(write=False)
        self.demo = demo
        self._Ainv = np.linalg.inv(A)

    def _name(self, j: int) -> str:
        return f"frame {j}" if self.names[j] == f"frame {j}" else f"frame {j} ({self.names[j]!r})"

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_poses(
        cls,
        R: Any,
        p: Any,
        time: bool = True,
        names: Sequence[str] | None = None,
        demo: int | None = None,
    ) -> Frames:
        """Frames from rotations and positions, optionally with a leading time coordinate.

        Args:
            R: orientations (or any invertible linear maps), shape (P, d, d) or (T, P, d, d).
            p: origins, shape (P, d) or (T, P, d).
            time: prepend a time coordinate that every frame passes through unchanged
                (``A = blockdiag(1, R)``, ``b = [0, p]``), for data ``[t, x]``.
        """
        R = as_array(R, "Frames.from_poses R")
        p = as_array(p, "Frames.from_poses p")
        if not time:
            return cls(R, p, names, demo)
        if R.ndim < 3:
            raise InputError(f"Frames.from_poses: R must be (P, d, d) or (T, P, d, d), got {R.shape}")
        d = R.shape[-1]
        A = np.zeros(R.shape[:-2] + (d + 1, d + 1))
        A[..., 0, 0] = 1.0
        A[..., 1:, 1:] = R
        b = np.zeros(p.shape[:-1] + (d + 1,))
        b[..., 1:] = p
        return cls(A, b, names, demo)

    # ------------------------------------------------------------------ views
    @property
    def P(self) -> int:
        """Number of frames."""
        return self.A.shape[-3]

    @property
    def D(self) -> int:
        """Dimension of the data."""
        return self.A.shape[-1]

    @property
    def T(self) -> int | None:
        """Number of steps, or None for constant frames."""
        return self.A.shape[0] if self.A.ndim == 4 else None

    @property
    def constant(self) -> bool:
        """True when the frames do not change with time."""
        return self.A.ndim == 3

    def at(self, t: int) -> Frames:
        """The (constant) frames at step ``t`` (constant frames return themselves)."""
        if self.constant:
            return self
        return Frames(self.A[t], self.b[t], self.names, self.demo)

    def __repr__(self) -> str:
        steps = "constant" if self.constant else f"T={self.T}"
        return f"Frames(P={self.P}, D={self.D}, {steps})"

    # ------------------------------------------------------------------ maps
    def to_local(self, x: np.ndarray) -> np.ndarray:
        """World data seen from every frame, ``z_j = A_j^-1 (x - b_j)``.

        Args:
            x: world data, shape (T, D) (T must match for time-varying frames).

        Returns:
            local data, shape (T, P, D).
        """
        x = np.asarray(x, dtype=float)
        if x.ndim != 2 or x.shape[1] != self.D:
            raise InputError(f"Frames.to_local: data must be (T, {self.D}), got {x.shape}")
        if not self.constant and x.shape[0] != self.T:
            where = "" if self.demo is None else f" of demo {self.demo}"
            raise InputError(f"Frames{where}: {self.T} steps of frames for {x.shape[0]} samples")
        diff = x[:, None, :] - self.b  # (T, P, D)
        if self.constant:
            return np.einsum("pij,tpj->tpi", self._Ainv, diff)
        return np.einsum("tpij,tpj->tpi", self._Ainv, diff)


def product_of_frames(
    means: np.ndarray, covariances: np.ndarray, frames: Frames
) -> tuple[np.ndarray, np.ndarray]:
    """World-frame mixture of a task-parameterized model for given frames.

    Each component's frame-local Gaussian ``N(mu_kj, Sigma_kj)`` is mapped to the world as
    ``N(A_j mu_kj + b_j, A_j Sigma_kj A_j^T)`` and the P results are multiplied
    (:func:`~occtrl.models.gaussian.gaussian_product`). The precision of frame j is formed as
    ``A_j^-T Sigma_kj^-1 A_j^-1`` from a Cholesky inverse, without inverting a product.

    Args:
        means: frame-local means, shape (K, P, D).
        covariances: frame-local full covariances, shape (K, P, D, D).
        frames: the P frames (constant, or over T steps).

    Returns:
        ``(means, covariances)`` in the world: shapes (K, D) and (K, D, D) for constant
        frames, (T, K, D) and (T, K, D, D) for time-varying ones.
    """
    means = finite_array(means, "product_of_frames: means", ndim=3)
    covariances = finite_array(covariances, "product_of_frames: covariances", ndim=4)
    if not isinstance(frames, Frames):
        raise InputError(f"product_of_frames: frames: expected a Frames, got {type(frames).__name__}")
    K, P, D = means.shape
    if (P, D) != (frames.P, frames.D) or covariances.shape != (K, P, D, D):
        raise InputError(
            f"product_of_frames: model has means {means.shape}, covariances {covariances.shape}; "
            f"frames have P={frames.P}, D={frames.D}"
        )
    try:
        L = np.linalg.cholesky(covariances)
    except np.linalg.LinAlgError:
        raise InputError("product_of_frames: covariances: a frame-local covariance is not positive definite") from None
    Linv = np.linalg.inv(L)
    Q_local = np.swapaxes(Linv, -1, -2) @ Linv  # (K, P, D, D)
    b, Ainv = frames.b, frames._Ainv
    if not frames.constant:  # broadcast over components: (T, 1, P, ...)
        b, Ainv = b[:, None], Ainv[:, None]
    mu_w = np.einsum("...pij,kpj->...kpi", frames.A, means) + b  # (..., K, P, D)
    Q_w = np.swapaxes(Ainv, -1, -2) @ Q_local @ Ainv
    mean, cov, _ = gaussian_product(mu_w, Q_w)
    return mean, cov


def local_sequences(demos: Any, frames: Sequence[Frames], who: str) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The world-frame demonstrations (T_m, D) and each seen from its frames (T_m, P, D)
    (shared by TP-GMM and TP-HSMM; ``who`` names the model in messages).

    Raises:
        InputError: a count, shape or step mismatch between demos and frames (named).
    """
    seqs = as_sequences(demos, name=f"{who} demos")
    if isinstance(frames, Frames) or len(frames) != len(seqs):
        n = 1 if isinstance(frames, Frames) else len(frames)
        raise InputError(f"{who}: {len(seqs)} demos but {n} Frames (give one Frames per demo)")
    P, D = frames[0].P, frames[0].D
    out = []
    for m, (x, f) in enumerate(zip(seqs, frames)):
        if not isinstance(f, Frames):
            raise InputError(f"{who}: frames of demo {m} must be a Frames, got {type(f).__name__}")
        if (f.P, f.D) != (P, D):
            raise InputError(f"{who}: demo {m} has P={f.P}, D={f.D} frames; demo 0 has P={P}, D={D}")
        if x.shape[1] != D:
            raise InputError(f"{who}: demo {m} has D={x.shape[1]} but its frames have D={D}")
        if not f.constant and f.T != x.shape[0]:
            raise InputError(f"{who}: demo {m} has {x.shape[0]} samples but {f.T} steps of frames")
        out.append(f.to_local(x))
    return seqs, out
