"""Abstract base of tasks: an error e(q), its Jacobian J(q) = de/dq and the drift J'(q, v) v."""

from __future__ import annotations

import abc

import numpy as np

from ..._validation import as_array, check_finite, check_real
from ...exceptions import InputError
from ..robot_state import RobotState


def weight_sqrt(weight: float | np.ndarray, dim: int, name: str) -> np.ndarray:
    """Square-root factor S (dim, dim) with S^T S = W of a task weight.

    Args:
        weight: scalar, diagonal (dim,) or full symmetric positive semi-definite
            precision (dim, dim) (e.g. a ``Reference``'s Q_t: minimal intervention, zero
            where the task is free). Units: 1 / [error]^2.
        dim: task dimension.
        name: task name for error messages.
    """
    w = np.array(weight, dtype=float)
    if not np.all(np.isfinite(w)):
        raise InputError(f"{name}: weight has non-finite entries")
    if w.ndim == 0:
        if w < 0:
            raise InputError(f"{name}: weight {float(w)} < 0")
        return np.sqrt(float(w)) * np.eye(dim)
    if w.shape == (dim,):
        if (w < 0).any():
            raise InputError(f"{name}: diagonal weight has negative entries")
        return np.diag(np.sqrt(w))
    if w.shape == (dim, dim):
        if not np.allclose(w, w.T, atol=1e-10 * max(1.0, np.abs(w).max())):
            raise InputError(f"{name}: full weight matrix is not symmetric")
        lam, V = np.linalg.eigh(w)
        if lam.min() < -1e-9 * max(1.0, lam.max()):
            raise InputError(f"{name}: weight matrix is not positive semi-definite (eigenvalue {lam.min():.3g})")
        return np.sqrt(np.clip(lam, 0.0, None))[:, None] * V.T
    raise InputError(f"{name}: weight must be a scalar, ({dim},) or ({dim}, {dim}); got shape {w.shape}")


class Task(abc.ABC):
    """A kinematic task: drive e(q) to zero (equality) or keep e(q) <= 0 (inequality).

    At velocity level with the displacement ``dq = v dt`` in the tangent space (nv,),
    an equality task asks ``J dq = -gain * e`` (linearisation of eq. 72) and an
    inequality task asks ``J dq <= -gain * e``. Within one level the equality rows are
    weighted by ``weight`` (task-space weight W^x of Fig. 16, bottom).

    Args:
        weight: scalar, diagonal (dim,) or full precision matrix (dim, dim), units
            1 / [error]^2 (see :func:`weight_sqrt`).
        gain: fraction of the error removed per step, in (0, 1].
        lm_damping: Levenberg-Marquardt damping: the task adds ``lm_damping * ||S e||^2`` to
            its level's Tikhonov weight (Sugihara 2011, "Solvability-unconcerned inverse
            kinematics by the Levenberg-Marquardt method", IEEE T-RO 27(5)): large steps towards
            targets out of reach are damped, small errors are not.

    Attributes:
        equality: True for equality tasks, False for inequalities.
        name: label used in messages and ``info``.
    """

    equality: bool = True
    #: True when the rows A do not depend on q (only b does): see :meth:`write_rhs`
    constant_rows: bool = False
    #: True when ``dim`` never changes (callers then skip checking it every step)
    fixed_dim: bool = False

    def __init__(self, weight: float | np.ndarray = 1.0, gain: float = 1.0, lm_damping: float = 0.0) -> None:
        who = type(self).__name__
        self.gain = check_real(gain, f"{who}: gain", strict=True, maximum=1.0)
        self.lm_damping = check_real(lm_damping, f"{who}: lm_damping")
        check_finite(as_array(weight, f"{who}: weight"), f"{who}: weight")  # (its shape is checked once dim is known)
        self.name = who
        self._weight: float | np.ndarray = weight
        self._sqrt: np.ndarray | None = None
        self.weight_version = 0  # counts set_weight calls (caches of weighted rows key on it)

    # ------------------------------------------------------------------ interface
    @property
    @abc.abstractmethod
    def dim(self) -> int:
        """Number of rows of the error."""

    @abc.abstractmethod
    def compute_error(self, state: RobotState) -> np.ndarray:
        """Task error e(q) (dim,) at ``state.q``."""

    @abc.abstractmethod
    def compute_jacobian(self, state: RobotState) -> np.ndarray:
        """Jacobian de/dq (dim, nv) at ``state.q``, w.r.t. the tangent displacement."""

    def prepare(self, state: RobotState) -> None:  # noqa: B027 (optional hook)
        """Called once per step before the error: tasks without a target capture one here."""

    def compute_drift(self, state: RobotState) -> np.ndarray:
        """Drift term ``J'(q, v) v`` (dim,): the task acceleration at zero joint acceleration,
        so that ``e'' = J a + J' v`` (a = dv/dt in the tangent space), at ``state.q, state.v``
        (``state.update(q, v)``). What an acceleration-level (inverse-dynamics) task needs
        besides :meth:`compute_error` and :meth:`compute_jacobian`.

        Raises:
            NotImplementedError: a task that does not define it.
        """
        raise NotImplementedError(f"{self.name}: no drift term J'v; implement compute_drift to use it at acceleration level")

    # ------------------------------------------------------------------ weights
    @property
    def weight(self) -> float | np.ndarray:
        """The weight as given (scalar, (dim,) or (dim, dim))."""
        return self._weight

    @weight.setter
    def weight(self, value: float | np.ndarray) -> None:
        self.set_weight(value)

    def set_weight(self, value: float | np.ndarray) -> None:
        """Set the weight (scalar, (dim,) or full (dim, dim) precision, e.g. ``ref.Q[t]``)."""
        self._sqrt = weight_sqrt(value, self.dim, self.name)
        self._weight = value
        self.weight_version += 1

    @property
    def _unit_weight(self) -> bool:
        """Weight 1 (the rows need no scaling)."""
        w = self._weight
        return isinstance(w, (int, float)) and float(w) == 1.0

    @property
    def weight_sqrt(self) -> np.ndarray:
        """S (dim, dim) with S^T S = weight."""
        if self._sqrt is None or self._sqrt.shape[0] != self.dim:
            self._sqrt = weight_sqrt(self._weight, self.dim, self.name)
        return self._sqrt

    # ------------------------------------------------------------------ rows
    def rows(self, state: RobotState) -> tuple[np.ndarray, np.ndarray]:
        """``(A, b)`` of the linearised task: ``A dq = b`` (equality, rows weighted by S)
        or ``A dq <= b`` (inequality, unweighted)."""
        self.prepare(state)
        e = self.compute_error(state)
        J = self.compute_jacobian(state)
        if self.equality:
            if self._unit_weight:
                return J, -self.gain * e
            S = self.weight_sqrt
            return S @ J, -self.gain * (S @ e)
        return J, -self.gain * e

    def write_rows(self, state: RobotState, A: np.ndarray, b: np.ndarray) -> None:
        """:meth:`rows` written into ``A`` (dim, nv) and ``b`` (dim,), views of a level's
        preallocated buffers (the IK's hot path; subclasses write without temporaries).
        :meth:`prepare` has been called for this state."""
        Ar, br = self.rows(state)
        A[...] = Ar
        b[...] = br

    def write_rhs(self, state: RobotState, b: np.ndarray) -> None:
        """Only ``b`` of :meth:`write_rows`, for tasks with ``constant_rows`` whose A the
        caller kept from an earlier write with the same ``weight_version``."""
        self.write_rows(state, np.empty((self.dim, state.nv)), b)

    def __repr__(self) -> str:
        kind = "equality" if self.equality else "inequality"
        return f"{self.name}(dim={self.dim}, {kind}, gain={self.gain})"
