"""The Reference: the contract between models and controllers.

A model fitted on demonstrations emits, for a horizon of ``T`` steps, a sequence of
targets ``mu_t`` and full precision matrices ``Q_t = Sigma_t^{-1}`` (chapter section 4.1,
eq. 46-47). A controller tracks the targets with the precisions as weights: directions in
which the demonstrations varied get low precision (minimal intervention), steps with
``Q_t = 0`` are unconstrained (via-point references).

This module imports nothing from ``occtrl.models`` or ``occtrl.control``, so both can use it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ._validation import as_array, check_count, check_dims, check_finite, check_real, open_npz
from .exceptions import DataFileError, InputError, OutOfRangeError

#: Default regularization added to covariances before inversion, in squared units of the
#: reference's coordinates (for LASA data in mm, 1e-6 mm^2).
DEFAULT_REG = 1e-6


def _sym(M: np.ndarray) -> np.ndarray:
    return 0.5 * (M + np.swapaxes(M, -1, -2))


def covariance_to_precision(cov: np.ndarray, reg: float = DEFAULT_REG) -> np.ndarray:
    """Invert stacked covariances by Cholesky, with a diagonal ``reg`` added first.

    Args:
        cov: covariances, shape (..., n, n).
        reg: added to the diagonal before inversion, in squared units of the data (>= 0).

    Returns:
        precisions, shape (..., n, n), exactly symmetric.

    Raises:
        InputError: if a matrix is not positive definite even after ``reg``.
    """
    cov = as_array(cov, "cov")
    reg = check_real(reg, "reg", unit="squared units of the reference")
    if cov.ndim < 2 or cov.shape[-1] != cov.shape[-2]:
        raise InputError(f"cov: expected square matrices (..., n, n), got shape {cov.shape}")
    check_finite(cov.reshape(-1, 1) if cov.size else cov, "cov")
    n = cov.shape[-1]
    S = _sym(cov) + reg * np.eye(n)
    try:
        L = np.linalg.cholesky(S)
    except np.linalg.LinAlgError:
        eig = np.linalg.eigvalsh(S.reshape(-1, n, n))
        bad = int(np.argmin(eig.min(axis=1)))
        raise InputError(
            f"covariance at step {bad} is not positive definite (min eigenvalue "
            f"{eig[bad].min():.3g}); increase reg"
        ) from None
    eye = np.broadcast_to(np.eye(n), S.shape)
    Linv = np.linalg.solve(L, eye)  # triangular in effect; n is small
    return _sym(np.swapaxes(Linv, -1, -2) @ Linv)


def precision_to_covariance(Q: np.ndarray, reg: float = DEFAULT_REG) -> np.ndarray:
    """Covariances from precisions; a diagonal ``reg`` (in inverse squared units) is added
    so that zero (free) precisions map to a large finite covariance ``1/reg``."""
    return covariance_to_precision(Q, reg)


#: Largest state dimension a Reference is built with (its precisions are (T, n, n)).
_MAX_DIM = 10**4


@dataclass(frozen=True, eq=False)
class Reference:
    """Time-varying targets and precisions for a horizon of ``T`` steps.

    Attributes:
        mu: targets, shape (T, n).
        Q: precision matrices, shape (T, n, n); symmetric positive semi-definite, zero on
            free steps.
        cov: covariances, shape (T, n, n), where the model that produced the reference
            has them (None otherwise).
        states: index of the model state active at each step, shape (T,), or None.
        dt: time step in seconds, or None when the reference is indexed by step only.
    """

    mu: np.ndarray
    Q: np.ndarray
    cov: np.ndarray | None = None
    states: np.ndarray | None = None
    dt: float | None = None

    def __post_init__(self) -> None:
        mu = as_array(self.mu, "Reference.mu")
        if mu.ndim == 1:
            mu = mu[:, None]
        if mu.ndim != 2:
            raise InputError(f"Reference.mu: expected shape (T, n), got {mu.shape}")
        T, n = mu.shape
        if T == 0 or n == 0:
            raise InputError(f"Reference.mu: a reference needs at least one step and one dimension, got shape {mu.shape}")
        check_finite(mu, "Reference.mu")
        Q = as_array(self.Q, "Reference.Q")
        if Q.shape == (n, n):
            Q = np.broadcast_to(Q, (T, n, n)).copy()
        if Q.shape != (T, n, n):
            raise InputError(f"Reference.Q: expected shape {(T, n, n)}, got {Q.shape}")
        Q = _check_psd(Q, "Reference.Q", "precision")
        cov = None
        if self.cov is not None:
            cov = as_array(self.cov, "Reference.cov")
            if cov.shape != (T, n, n):
                raise InputError(f"Reference.cov: expected shape {(T, n, n)}, got {cov.shape}")
            cov = _check_psd(cov, "Reference.cov", "covariance")
        states = None if self.states is None else _check_states(self.states, T)
        dt = None if self.dt is None else check_real(self.dt, "Reference.dt", strict=True, unit="s")
        for name, val in (("mu", mu), ("Q", Q), ("cov", cov), ("states", states)):
            if val is not None:
                val.setflags(write=False)
            object.__setattr__(self, name, val)
        object.__setattr__(self, "dt", dt)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_covariances(
        cls,
        mu: np.ndarray,
        cov: np.ndarray,
        reg: float = DEFAULT_REG,
        states: np.ndarray | None = None,
        dt: float | None = None,
    ) -> Reference:
        """Build from targets (T, n) and covariances (T, n, n); ``Q = (cov + reg I)^-1``.

        Args:
            reg: regularization in squared units of ``mu`` (>= 0).
        """
        cov = as_array(cov, "cov", ndim=3)
        return cls(mu, covariance_to_precision(cov, reg), cov=cov, states=states, dt=dt)

    @classmethod
    def via_points(
        cls,
        T: int,
        points: Mapping[int, tuple[Any, Any]],
        n: int | None = None,
        dt: float | None = None,
    ) -> Reference:
        """A reference that is free (Q = 0) except at the given steps.

        Args:
            T: horizon (steps).
            points: ``{step: (target (n,), precision (n, n) or scalar)}``; negative steps count
                from the end.
            n: dimension (inferred from the first point when None).
        """
        T = check_count(T, "via_points: T")
        if not points:
            raise InputError("via_points: no via-point given")
        first = np.atleast_1d(as_array(next(iter(points.values()))[0], "via_points: target"))
        n = first.size if n is None else check_count(n, "via_points: n (dimension)", maximum=_MAX_DIM)
        mu = np.zeros((T, n))
        Q = np.zeros((T, n, n))
        for step, (target, prec) in points.items():
            t = step + T if step < 0 else step
            if not 0 <= t < T:
                raise InputError(f"via_points: step {step} outside horizon {T}")
            target = np.atleast_1d(as_array(target, f"via_points: target at step {step}"))
            if target.shape != (n,):
                raise InputError(f"via_points: target at step {step} has shape {target.shape}, expected ({n},)")
            prec = as_array(prec, f"via_points: precision at step {step}")
            if prec.ndim != 0 and prec.shape != (n, n):
                raise InputError(f"via_points: precision at step {step} has shape {prec.shape}, expected a scalar or ({n}, {n})")
            mu[t] = target
            Q[t] = prec * np.eye(n) if prec.ndim == 0 else prec
        return cls(mu, Q, dt=dt)

    @classmethod
    def _unchecked(cls, mu: np.ndarray, Q: np.ndarray, cov: np.ndarray | None, states: np.ndarray | None, dt: float | None) -> Reference:
        """A Reference from parts of one that was already validated (slices): skips the
        symmetry and eigenvalue checks, which dominate the cost of a time window."""
        ref = object.__new__(cls)
        for name, val in (("mu", mu), ("Q", Q), ("cov", cov), ("states", states)):
            if val is not None:
                val = np.array(val, copy=True)
                val.setflags(write=False)
            object.__setattr__(ref, name, val)
        object.__setattr__(ref, "dt", dt)
        return ref

    # ------------------------------------------------------------------ views
    @property
    def T(self) -> int:
        """Number of steps."""
        return self.mu.shape[0]

    @property
    def n(self) -> int:
        """Dimension of the targets."""
        return self.mu.shape[1]

    def __len__(self) -> int:
        return self.T

    def __repr__(self) -> str:
        free = int((np.abs(self.Q).max(axis=(1, 2)) == 0).sum())
        return f"Reference(T={self.T}, n={self.n}, free_steps={free}, dt={self.dt})"

    def __getitem__(self, index: int | slice | Sequence[int] | np.ndarray) -> Reference:
        """A time window: ``ref[10:50]``, ``ref[[0, 5, 9]]``, a boolean mask over the T steps,
        or one step ``ref[3]``.

        Raises:
            OutOfRangeError: (an IndexError) a step outside the horizon, or a window without any step.
        """
        if isinstance(index, (int, np.integer)):
            t = int(index)
            if not -self.T <= t < self.T:
                raise OutOfRangeError(f"Reference: step {t} outside the horizon of T={self.T} steps")
            t %= self.T
            index = slice(t, t + 1)
        elif not isinstance(index, slice):
            idx = np.asarray(index)
            if idx.dtype.kind == "b" and idx.shape == (self.T,):  # a mask over the steps
                idx = np.flatnonzero(idx)
            if idx.dtype.kind not in "iu" or idx.ndim != 1:
                raise OutOfRangeError(f"Reference: index with a slice, a step or a 1-D list of steps, got {index!r}")
            bad = np.flatnonzero((idx < -self.T) | (idx >= self.T))
            if bad.size:
                raise OutOfRangeError(f"Reference: step {int(idx[bad[0]])} outside the horizon of T={self.T} steps")
            index = idx
        steps = np.arange(self.T)[index]
        if steps.size == 0:
            raise OutOfRangeError(f"Reference: the window {index!r} holds no step of the horizon T={self.T}")
        return Reference._unchecked(
            self.mu[index],
            self.Q[index],
            None if self.cov is None else self.cov[index],
            None if self.states is None else self.states[index],
            self.dt,
        )

    def select(self, dims: Sequence[int]) -> Reference:
        """Marginal reference on a subset of dimensions.

        The marginal precision is the Schur complement ``Q_aa - Q_ab Q_bb^+ Q_ba``, which is
        the inverse of the marginal covariance when ``Q`` is invertible and stays valid
        (zero) on free steps.
        """
        a = check_dims(dims, self.n, "Reference.select")
        b = np.setdiff1d(np.arange(self.n), a)
        Qaa = self.Q[:, a[:, None], a]
        if b.size:
            Qab = self.Q[:, a[:, None], b]
            Qbb_pinv = np.linalg.pinv(self.Q[:, b[:, None], b], hermitian=True)
            Qaa = Qaa - Qab @ Qbb_pinv @ np.swapaxes(Qab, 1, 2)
        cov = None if self.cov is None else self.cov[:, a[:, None], a]
        return Reference(self.mu[:, a], _sym(Qaa), cov, self.states, self.dt)

    def embed(self, n: int, dims: Sequence[int]) -> Reference:
        """Place this reference into ``n`` dimensions at ``dims``, the others free.

        E.g. a position reference into the state ``[x, dx]`` of a double integrator:
        ``ref.embed(4, [0, 1])``.
        """
        n = check_count(n, "Reference.embed: n (dimension)", maximum=_MAX_DIM)
        d = check_dims(dims, n, "Reference.embed")
        if d.size != self.n:
            raise InputError(f"Reference.embed: {d.size} dims given for a {self.n}-D reference")
        mu = np.zeros((self.T, n))
        mu[:, d] = self.mu
        Q = np.zeros((self.T, n, n))
        Q[:, d[:, None], d] = self.Q
        return Reference(mu, Q, states=self.states, dt=self.dt)

    def covariances(self, reg: float = DEFAULT_REG) -> np.ndarray:
        """Covariances (T, n, n): the stored ones, else ``(Q + reg I)^-1`` (``reg`` in inverse
        squared units; a free step maps to ``I / reg``)."""
        reg = check_real(reg, "reg", unit="inverse squared units")
        if self.cov is not None:
            return self.cov.copy()
        return precision_to_covariance(self.Q, reg)

    # ------------------------------------------------------------------ persistence
    def save(self, path: str | Path) -> None:
        """Write to ``.npz`` (no pickle)."""
        arrays: dict[str, np.ndarray] = {"mu": self.mu, "Q": self.Q}
        if self.cov is not None:
            arrays["cov"] = self.cov
        if self.states is not None:
            arrays["states"] = self.states
        if self.dt is not None:
            arrays["dt"] = np.array(self.dt)
        np.savez(path, **arrays)

    @classmethod
    def load(cls, path: str | Path) -> Reference:
        """Read a reference written by :meth:`save`.

        Raises:
            DataFileError: the file is missing, not an ``.npz`` archive, or lacks ``mu``/``Q``
                (the message names the file).
        """
        with open_npz(path, "reference") as f:
            missing = [k for k in ("mu", "Q") if k not in f.files]
            if missing:
                raise DataFileError(f"{path}: not a saved Reference (no {', '.join(missing)} in the archive)")
            try:
                return cls(
                    f["mu"],
                    f["Q"],
                    f["cov"] if "cov" in f.files else None,
                    f["states"] if "states" in f.files else None,
                    float(f["dt"]) if "dt" in f.files else None,
                )
            except InputError as exc:
                raise DataFileError(f"{path}: invalid reference ({exc})") from None


def _check_psd(M: np.ndarray, name: str, what: str) -> np.ndarray:
    """Finite, symmetric (to 1e-8 relative) and positive semi-definite (eigenvalues above
    ``-1e-8`` times the matrix's largest entry) matrices (T, n, n); the symmetric part."""
    T = M.shape[0]
    check_finite(M.reshape(T, -1), name)
    asym = np.abs(M - np.swapaxes(M, 1, 2)).max(axis=(1, 2))
    scale = np.maximum(1.0, np.abs(M).max(axis=(1, 2)))
    bad = np.flatnonzero(asym > 1e-8 * scale)
    if bad.size:
        raise InputError(f"{name}: {what} at step {bad[0]} is not symmetric")
    M = _sym(M)
    eigmin = np.linalg.eigvalsh(M).min(axis=1)
    bad = np.flatnonzero(eigmin < -1e-8 * scale)
    if bad.size:
        raise InputError(f"{name}: {what} at step {bad[0]} is not positive semi-definite (eigenvalue {eigmin[bad[0]]:.3g})")
    return M


def _check_states(states: Any, T: int) -> np.ndarray:
    """State labels (T,): integers (negative labels mark free steps, e.g. IOC's -1)."""
    s = np.array(states, copy=True)
    if s.shape != (T,):
        raise InputError(f"Reference.states: expected shape ({T},), got {s.shape}")
    if s.dtype.kind == "f":
        bad = np.flatnonzero(~np.isfinite(s) | (s != np.round(s)))
        if bad.size:
            raise InputError(f"Reference.states: step {bad[0]} has state {s[bad[0]]}, not an integer")
    elif s.dtype.kind not in "iub":
        raise InputError(f"Reference.states: expected integer state labels, got dtype {s.dtype}")
    return s.astype(int)
