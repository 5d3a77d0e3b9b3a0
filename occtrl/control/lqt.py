"""Linear quadratic tracking (LQT) of a :class:`~occtrl.reference.Reference` (chapter eq. 46-63).

For a discrete linear system ``x_{t+1} = A_t x_t + B_t u_t`` (eq. 46) and a reference
``(mu_t, Q_t)``, ``t = 0 .. T-1``, the controls ``u_0 .. u_{T-2}`` minimize (eq. 47)::

    c = sum_{t=0}^{T-1} (mu_t - x_t)' Q_t (mu_t - x_t) + sum_{t=0}^{T-2} u_t' R_t u_t

with ``x_0`` given (its term is a constant). Three solvers give the same trajectory:

* ``"recursive"`` (eq. 53-57): backward Riccati pass with feedforward, then a forward
  rollout of the time-varying affine policy ``u_t = k_t - K_t x_t``. O(T) time and memory;
  the loop runs in a compiled kernel (see :mod:`occtrl.control._riccati`).
* ``"batch"`` (eq. 48-52): the whole horizon at once. Eq. (50) is the reduced (condensed)
  form of the optimality conditions of the problem with states as variables; we solve
  that sparse KKT system, ordered by time step so that it is banded (bandwidth
  ``2n + m - 1``), by one banded LU factorization: O(T) instead of the dense
  ``(S^u' Q S^u + R)^{-1}``. The factorization is kept for the covariances of eq. (52)
  (computed on request), :meth:`LQTSolution.sample`, and exact re-solves from new starts.
* ``"augmented"`` (eq. 58-63): regulation of ``[x; 1]`` with the augmented precision of
  eq. (59), by the Riccati recursion without feedforward term (eq. 61-63).

Example::

    sys = oc.control.Integrator(dim=2, order=2, dt=0.01)       # state [x, dx], n = 4
    sol = oc.control.lqt(sys, ref, R=1e-3, x0=np.zeros(4))     # ref: Reference over n = 4
    sol.x, sol.u, sol.K                                        # (T, 4), (T-1, 2), (T-1, 2, 4)
    x, u = sol.rollout(x0 + 0.1)                               # perturbed start, same gains
"""

from __future__ import annotations

import warnings
from functools import lru_cache
from typing import Any

import numpy as np
import scipy.linalg
import scipy.sparse

from .._validation import as_array, check_finite
from ..exceptions import InputError, SolverError
from ..reference import Reference
from . import _riccati
from .system import Integrator, LinearSystem

METHODS = ("recursive", "batch", "augmented")


# ---------------------------------------------------------------------------- inputs
def control_weights(R: Any, m: int, T: int) -> np.ndarray:
    """Validate the control weight and return it as (m, m) or (T-1, m, m).

    Args:
        R: scalar (``R I``), (m, m), or per step (T-1, m, m); symmetric positive definite.
        m: control dimension.
        T: horizon in steps.

    Raises:
        InputError: on a wrong shape, non-symmetric or non-positive-definite weight (naming
            the step).
    """
    R = as_array(R, "R")
    check_finite(R.reshape(1, -1), "R")
    if R.ndim == 0:
        if not R > 0:
            raise InputError(f"R must be positive definite; got the scalar {float(R)}")
        return float(R) * np.eye(m)
    if R.shape == (m, m):
        if np.abs(R - R.T).max() > 1e-10 * max(1.0, np.abs(R).max()):
            raise InputError("R is not symmetric")
        R = 0.5 * (R + R.T)
        try:
            np.linalg.cholesky(R)
        except np.linalg.LinAlgError:
            raise InputError(
                f"R is not positive definite (min eigenvalue {np.linalg.eigvalsh(R).min():.3g})"
            ) from None
        return R
    if R.shape != (T - 1, m, m):
        raise InputError(f"R: expected a scalar, ({m}, {m}) or ({T - 1}, {m}, {m}), got {R.shape}")
    scale = np.maximum(1.0, np.abs(R).max(axis=(1, 2)))
    bad = np.flatnonzero(np.abs(R - np.swapaxes(R, 1, 2)).max(axis=(1, 2)) > 1e-10 * scale)
    if bad.size:
        raise InputError(f"R at step {bad[0]} is not symmetric")
    R = 0.5 * (R + np.swapaxes(R, 1, 2))
    eig = np.linalg.eigvalsh(R).min(axis=1)
    bad = np.flatnonzero(~(eig > 0))
    if bad.size:
        raise InputError(f"R at step {bad[0]} is not positive definite (min eigenvalue {eig[bad[0]]:.3g})")
    return R


def _match_reference(system: LinearSystem, reference: Reference) -> Reference:
    """Check that the reference is over the state (no silent embedding, see :func:`lqt`)."""
    if not isinstance(reference, Reference):
        raise InputError(f"reference: expected an occtrl Reference, got {type(reference).__name__}")
    n = system.n
    if reference.n == n:
        if reference.dt is not None and system.dt is not None and not np.isclose(reference.dt, system.dt):
            warnings.warn(
                f"reference dt = {reference.dt} differs from the system dt = {system.dt}", UserWarning, stacklevel=3
            )
        return reference
    if isinstance(system, Integrator) and reference.n == system.dim:
        hint = f"; for a position reference use reference.embed({n}, system.position_dims())"
    else:
        hint = f"; embed a partial reference with reference.embed({n}, dims)"
    raise InputError(f"reference has dimension {reference.n} but the system state has n = {n}{hint}")


def _initial_state(x0: Any, n: int) -> np.ndarray:
    x0 = as_array(x0, "x0")
    if x0.shape != (n,):
        raise InputError(f"x0: expected shape ({n},), got {x0.shape}")
    bad = np.flatnonzero(~np.isfinite(x0))
    if bad.size:
        raise InputError(f"x0: non-finite value ({x0[bad[0]]}) at dimension {bad[0]}")
    return x0


# ---------------------------------------------------------------------------- solution
class LQTSolution:
    """Result of :func:`lqt`.

    Attributes:
        x: optimal states (T, n), ``x[0] = x0``.
        u: optimal controls (T-1, m).
        K: feedback gains (T-1, m, n) of the policy ``u_t = k_t - K_t x_t`` (recursive and
            augmented methods; None for batch, which is open loop).
        k: feedforward terms (T-1, m) of that policy (None for batch).
        P: value matrices (T, n, n) of ``V_t(x) = x' P_t x - 2 p_t' x + c_t`` (recursive);
            (T, n+1, n+1) on ``[x; 1]`` (augmented); None for batch.
        p: value linear terms (T, n) (recursive only).
        method: the solver used.
        reference: the Reference tracked (over the state).
        system: the system.
        R: control weights (m, m) or (T-1, m, m).
        backend: ``"c"`` or ``"numpy"`` for the Riccati loop, ``"banded"`` for batch.
    """

    def __init__(
        self,
        x: np.ndarray,
        u: np.ndarray,
        method: str,
        reference: Reference,
        system: LinearSystem,
        R: np.ndarray,
        K: np.ndarray | None = None,
        k: np.ndarray | None = None,
        P: np.ndarray | None = None,
        p: np.ndarray | None = None,
        backend: str = "",
        _kkt: _BandedKKT | None = None,
    ) -> None:
        self.x, self.u, self.K, self.k, self.P, self.p = x, u, K, k, P, p
        self.method, self.reference, self.system, self.R, self.backend = method, reference, system, R, backend
        self._kkt = _kkt
        self._cov: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def T(self) -> int:
        return self.x.shape[0]

    @property
    def feedforward(self) -> np.ndarray:
        """The chapter's ``f_t`` of ``u_t = K_t (mu_t - x_t) + f_t`` (eq. 55, 57), (T-1, m)."""
        self._need_gains("feedforward")
        return self.k - np.einsum("tij,tj->ti", self.K, self.reference.mu[:-1])

    def control(self, t: int, x: np.ndarray) -> np.ndarray:
        """Feedback command ``u_t = k_t - K_t x`` at step ``t`` for a measured state.

        Args:
            t: step, ``0 <= t < T-1`` (negative counts from the end).
            x: state (n,) or states (N, n).

        Returns:
            control (m,) or (N, m).
        """
        self._need_gains("control")
        T1 = self.T - 1
        if not -T1 <= t < T1:
            raise InputError(f"control: step {t} outside 0 .. {T1 - 1}")
        return self.k[t] - np.asarray(x, float) @ self.K[t].T

    def cost(self, x: np.ndarray | None = None, u: np.ndarray | None = None) -> float:
        """Cost (eq. 47) of a trajectory (default: this solution), the ``x_0`` term included."""
        x = self.x if x is None else np.asarray(x, float)
        u = self.u if u is None else np.asarray(u, float)
        e = self.reference.mu - x
        R = np.broadcast_to(self.R, (self.T - 1, *self.R.shape[-2:]))
        return float(np.einsum("ti,tij,tj->", e, self.reference.Q, e) + np.einsum("ti,tij,tj->", u, R, u))

    def rollout(self, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Trajectory from another start: the feedback policy (recursive, augmented) or the
        exact re-solve with the kept factorization (batch) — the same optimum for this model.

        Args:
            x0: initial state (n,), or a batch (N, n).

        Returns:
            ``x`` (T, n) and ``u`` (T-1, m), or (N, T, n) and (N, T-1, m).
        """
        n = self.system.n
        x0 = as_array(x0, "x0")
        if x0.shape[-1:] != (n,) or x0.ndim not in (1, 2):
            raise InputError(f"x0: expected shape ({n},) or (N, {n}), got {x0.shape}")
        check_finite(np.atleast_2d(x0), "x0")
        if self._kkt is not None:
            return self._kkt.solve(np.atleast_2d(x0), self.reference, batch=x0.ndim == 2)
        A, B = _system_matrices(self.system, self.T)
        return _riccati.rollout(A, B, self.K, self.k, x0)

    def _need_gains(self, what: str) -> None:
        if self.K is None:
            raise InputError(f"{what}: the batch solution is open loop; use method='recursive' for gains")

    # -- eq. (52): distributions of the batch solution
    def _covariances(self) -> tuple[np.ndarray, np.ndarray]:
        if self._kkt is None:
            raise InputError("covariances (eq. 52) are computed by the batch method: use method='batch'")
        if self._cov is None:
            self._cov = self._kkt.covariances()
        return self._cov

    @property
    def cov_u(self) -> np.ndarray:
        """Control-space covariance ``(S^u' Q S^u + R)^{-1}`` (eq. 52 with sigma = 1), ((T-1) m, (T-1) m).

        Computed on first access from the kept factorization (batch method only); O(T^2) memory.
        """
        return self._covariances()[0]

    @property
    def cov_x(self) -> np.ndarray:
        """State-space covariance ``S^u (S^u' Q S^u + R)^{-1} S^u'`` (eq. 52, sigma = 1), (T n, T n).

        Rows and columns of ``x_0`` are zero (the start is given).
        """
        return self._covariances()[1]

    def covariances(self, sigma: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """``(sigma cov_u, sigma cov_x)`` (eq. 52); per-step state covariances are the
        diagonal blocks ``cov_x.reshape(T, n, T, n)[t, :, t]``."""
        cu, cx = self._covariances()
        return sigma * cu, sigma * cx

    def sample(
        self, n_samples: int, sigma: float = 1.0, random_state: np.random.Generator | int | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Draw trajectories from ``N(u_hat, Sigma^u)`` mapped through the dynamics (eq. 51-52).

        Args:
            n_samples: number of trajectories.
            sigma: scale of the covariance (the chapter's sigma).
            random_state: numpy Generator or seed.

        Returns:
            states (n_samples, T, n) and controls (n_samples, T-1, m).
        """
        rng = np.random.default_rng(random_state)
        S = sigma * self.cov_u
        w, V = np.linalg.eigh(S)  # PSD square root: robust where S is nearly singular
        L = V * np.sqrt(np.clip(w, 0.0, None))
        u = self.u.reshape(-1) + rng.standard_normal((n_samples, S.shape[0])) @ L.T
        u = u.reshape(n_samples, self.T - 1, -1)
        A, B = self.system.matrices(self.T)
        x = np.empty((n_samples, self.T, self.system.n))
        x[:, 0] = self.x[0]
        for t in range(self.T - 1):
            x[:, t + 1] = x[:, t] @ A[t].T + u[:, t] @ B[t].T
        return x, u

    def __repr__(self) -> str:
        n, m = self.system.n, self.system.m
        return f"LQTSolution(method={self.method!r}, T={self.T}, n={n}, m={m}, cost={self.cost():.6g})"


# ---------------------------------------------------------------------------- batch (banded KKT)
@lru_cache(maxsize=32)
def _kkt_pattern(T: int, n: int, m: int) -> tuple[np.ndarray, int]:
    """Flat positions in LAPACK band storage of the KKT entries, in the order their values are
    assembled, and the block size.

    Unknowns per step t (block of size b = 2n + m, the last one without u):
    ``[lambda_t, x_t, u_t]``; rows in the same order: the constraint that ``lambda_t``
    multiplies (``x_0 = x0``, ``x_t - A x_{t-1} - B u_{t-1} = 0``), stationarity in ``x_t``
    (``Q_t x_t + lambda_t - A_t' lambda_{t+1} = Q_t mu_t``), stationarity in ``u_t``
    (``R_t u_t - B_t' lambda_{t+1} = 0``). The matrix is symmetric with bandwidth b - 1.
    """
    b = 2 * n + m
    o = np.arange(T) * b  # block offsets
    i_n = np.arange(n)

    def block(r0: np.ndarray, c0: np.ndarray, nr: int, nc: int) -> tuple[np.ndarray, np.ndarray]:
        r = r0[:, None, None] + np.arange(nr)[None, :, None]
        c = c0[:, None, None] + np.arange(nc)[None, None, :]
        return np.broadcast_arrays(r, c)

    rows, cols = [], []
    for r, c in (
        block(o + n, o + n, n, n),  # Q_t
        block(o[:-1] + 2 * n, o[:-1] + 2 * n, m, m),  # R_t
        block(o[1:], o[:-1] + n, n, n),  # -A_t  (constraint rows)
        block(o[:-1] + n, o[1:], n, n),  # -A_t' (stationarity rows)
        block(o[1:], o[:-1] + 2 * n, n, m),  # -B_t
        block(o[:-1] + 2 * n, o[1:], m, n),  # -B_t'
    ):
        rows.append(r.reshape(-1))
        cols.append(c.reshape(-1))
    eye_r = (o[:, None] + i_n).reshape(-1)  # identity couplings lambda_t <-> x_t
    rows += [eye_r, eye_r + n]
    cols += [eye_r + n, eye_r]
    r, c = np.concatenate(rows), np.concatenate(cols)
    k = b - 1
    # band storage ab[kl + ku + i - j, j] = a[i, j] (kl = ku = k), column-major as LAPACK reads it
    flat = c * (3 * k + 1) + (2 * k + r - c)
    flat.setflags(write=False)
    return flat, b


class _BandedKKT:
    """Banded LU of the LQT optimality system, kept for re-solves and eq. (52)."""

    def __init__(self, system: LinearSystem, ref: Reference, R: np.ndarray) -> None:
        T, n, m = ref.T, system.n, system.m
        A, B = system.matrices(T)
        Rs = np.broadcast_to(R, (T - 1, m, m))
        flat, b = _kkt_pattern(T, n, m)
        vals = np.concatenate(
            [
                ref.Q.reshape(-1),
                Rs.reshape(-1),
                -A.reshape(-1),
                -np.swapaxes(A, 1, 2).reshape(-1),
                -B.reshape(-1),
                -np.swapaxes(B, 1, 2).reshape(-1),
                np.ones(2 * T * n),
            ]
        )
        N = T * b - m
        kl = ku = b - 1
        ab = np.zeros((2 * kl + ku + 1, N), order="F")
        ab.ravel(order="F")[flat] = vals  # LAPACK band storage (dgbtrf layout)
        lu, piv, info = scipy.linalg.lapack.dgbtrf(ab, kl, ku, overwrite_ab=True)
        if info != 0:
            raise SolverError(f"batch LQT: the KKT matrix is singular (LAPACK dgbtrf info={info})")
        self.lu, self.piv, self.kl, self.ku, self.b, self.N = lu, piv, kl, ku, b, N
        self.T, self.n, self.m = T, n, m

    def _solve(self, rhs: np.ndarray) -> np.ndarray:
        z, info = scipy.linalg.lapack.dgbtrs(self.lu, self.kl, self.ku, rhs, self.piv)
        if info != 0:
            raise SolverError(f"batch LQT: LAPACK dgbtrs info={info}")
        return z

    def solve(self, x0: np.ndarray, ref: Reference, batch: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """States and controls from each start in ``x0`` (N, n)."""
        T, n, m, b = self.T, self.n, self.m, self.b
        N0 = x0.shape[0]
        rhs = np.zeros((T, b, N0))
        rhs[:, n : 2 * n] = np.einsum("tij,tj->ti", ref.Q, ref.mu)[:, :, None]
        rhs[0, :n] = x0.T
        z = self._solve(rhs.reshape(T * b, N0)[: self.N])
        z = np.concatenate([z, np.zeros((m, N0))]).reshape(T, b, N0)
        x = np.moveaxis(z[:, n : 2 * n], 2, 0)
        u = np.moveaxis(z[:-1, 2 * n :], 2, 0)
        return (x, u) if batch else (x[0], u[0])

    def covariances(self) -> tuple[np.ndarray, np.ndarray]:
        """``(S^u' Q S^u + R)^{-1}`` and ``S^u (.)^{-1} S^u'`` (eq. 52) as blocks of the KKT inverse.

        With ``Z = [S^u; I]`` a basis of the homogeneous dynamics, the (x, u) block of the
        inverse KKT matrix is ``Z (Z' H Z)^{-1} Z'`` with ``Z' H Z = S^u' Q S^u + R``.
        """
        T, n, m, b = self.T, self.n, self.m, self.b
        o = np.arange(T) * b
        ix = (o[:, None] + n + np.arange(n)).reshape(-1)
        iu = (o[:-1, None] + 2 * n + np.arange(m)).reshape(-1)
        idx = np.concatenate([ix, iu])
        rhs = np.zeros((self.N, idx.size))
        rhs[idx, np.arange(idx.size)] = 1.0
        Z = self._solve(rhs)[idx]
        Z = 0.5 * (Z + Z.T)
        nx = ix.size
        return Z[nx:, nx:], Z[:nx, :nx]


# ---------------------------------------------------------------------------- lifted form, eq. (48)
def lifted(system: LinearSystem, T: int) -> tuple[scipy.sparse.csr_array, scipy.sparse.csr_array]:
    """The lifted matrices ``x = S^x x_0 + S^u u`` of eq. (48), as sparse arrays.

    Block row t of ``S^x`` is ``A_{t-1} ... A_0``; block (t, s) of ``S^u`` (s < t) is
    ``A_{t-1} ... A_{s+1} B_s``. ``S^u`` is block lower triangular with O(T^2) blocks: use
    it for analysis and small horizons (the batch solver does not form it).

    Returns:
        ``S^x`` (T n, n) and ``S^u`` (T n, (T-1) m).
    """
    n, m = system.n, system.m
    A, B = system.matrices(T)
    Sx = np.empty((T, n, n))
    Su = np.zeros((T, n, T - 1, m))
    Sx[0] = np.eye(n)
    for t in range(T - 1):
        Sx[t + 1] = A[t] @ Sx[t]
        Su[t + 1, :, :t] = np.einsum("ij,jsk->isk", A[t], Su[t, :, :t])
        Su[t + 1, :, t] = B[t]
    return (
        scipy.sparse.csr_array(Sx.reshape(T * n, n)),
        scipy.sparse.csr_array(Su.reshape(T * n, (T - 1) * m)),
    )


# ---------------------------------------------------------------------------- augmented, eq. (58)-(59)
def augmented_precision(Q: np.ndarray, mu: np.ndarray) -> np.ndarray:
    """Augmented precisions of eq. (59) on ``[x; 1]``, (T, n+1, n+1).

    Eq. (59) inverts ``[[Q^{-1} + mu mu', mu], [mu', 1]]``; its closed form
    ``[[Q, -Q mu], [-mu' Q, 1 + mu' Q mu]]`` (block inversion) is the same matrix, and it is
    also defined for singular ``Q`` (free steps, partial precisions), so we use it. Then
    ``[x; 1]' Q~ [x; 1] = (x - mu)' Q (x - mu) + 1``.

    Args:
        Q: precisions (T, n, n); mu: targets (T, n).
    """
    T, n = mu.shape
    Qmu = np.einsum("tij,tj->ti", Q, mu)
    Qa = np.empty((T, n + 1, n + 1))
    Qa[:, :n, :n] = Q
    Qa[:, :n, n] = -Qmu
    Qa[:, n, :n] = -Qmu
    Qa[:, n, n] = 1.0 + np.einsum("ti,ti->t", mu, Qmu)
    return Qa


def augmented_system(system: LinearSystem, T: int) -> tuple[np.ndarray, np.ndarray]:
    """``A~ = blkdiag(A, 1)`` and ``B~ = [B; 0]`` of eq. (58), constant or stacked (T-1, ...)."""
    n, m = system.n, system.m
    A, B = _system_matrices(system, T)
    lead = A.shape[:-2]
    Aa = np.zeros((*lead, n + 1, n + 1))
    Aa[..., :n, :n] = A
    Aa[..., n, n] = 1.0
    Ba = np.zeros((*lead, n + 1, m))
    Ba[..., :n, :] = B
    return Aa, Ba


class _AugmentedSolution(LQTSolution):
    """Augmented-state solution: ``K~`` (T-1, m, n+1) is kept and split into ``K``, ``k``."""

    def __init__(self, *args: Any, Ka: np.ndarray, **kw: Any) -> None:
        super().__init__(*args, **kw)
        self.K_augmented = Ka  # eq. (62)-(63): u_t = -K~_t [x_t; 1]


def _system_matrices(system: LinearSystem, T: int) -> tuple[np.ndarray, np.ndarray]:
    """(n, n), (n, m) for a time-invariant system (no broadcast copies), else the stacks."""
    return system.matrices(T) if system.time_varying else (system.A, system.B)


# ---------------------------------------------------------------------------- entry point
def lqt(
    system: LinearSystem,
    reference: Reference,
    R: Any,
    x0: Any,
    method: str = "recursive",
    backend: str = "auto",
) -> LQTSolution:
    """Linear quadratic tracking of ``reference`` by ``system`` from ``x0`` (eq. 47).

    Args:
        system: a :class:`LinearSystem` (e.g. :class:`Integrator`), constant or time-varying.
        reference: a :class:`Reference` over the state (dimension n; targets (T, n),
            precisions (T, n, n), zero on free steps); the horizon is ``T = reference.T``.
            A reference over part of the state is not embedded silently (a 4-D [x, dx]
            reference and a 4-D position state look alike): pass
            ``reference.embed(n, system.position_dims())`` for positions only.
        R: control weight: scalar, (m, m), or per step (T-1, m, m); positive definite.
        x0: initial state (n,).
        method: ``"recursive"`` (eq. 53-57), ``"batch"`` (eq. 48-52) or ``"augmented"``
            (eq. 58-63).
        backend: Riccati loop for recursive/augmented: ``"auto"``, ``"c"`` or ``"numpy"``.

    Returns:
        An :class:`LQTSolution`.

    Raises:
        InputError: mismatched dimensions, non-positive-definite ``R``, non-finite ``x0``,
            unknown method.
    """
    if not isinstance(system, LinearSystem):
        raise InputError(f"system: expected an occtrl LinearSystem, got {type(system).__name__}")
    ref = _match_reference(system, reference)
    T = ref.T
    if T < 2:
        raise InputError(f"reference: the horizon needs at least 2 steps, got T = {T}")
    n, m = system.n, system.m
    Rw = control_weights(R, m, T)
    x0 = _initial_state(x0, n)
    if system.time_varying:
        system.matrices(T)  # raises if the system is shorter than the horizon
    if method == "batch":
        kkt = _BandedKKT(system, ref, Rw)
        x, u = kkt.solve(x0[None], ref)
        return LQTSolution(x, u, "batch", ref, system, Rw, backend="banded", _kkt=kkt)
    if backend not in ("auto", "c", "numpy"):
        raise InputError(f"backend must be 'auto', 'c' or 'numpy', got {backend!r}")
    if backend == "c" and not _riccati.kernel_available():
        raise InputError("backend='c': the compiled Riccati kernel is not available (no C compiler?)")
    used = "c" if backend != "numpy" and _riccati.kernel_available() else "numpy"
    A, B = _system_matrices(system, T)
    if method == "recursive":
        q = np.einsum("tij,tj->ti", ref.Q, ref.mu)
        P, p, K, k = _riccati.riccati(A, B, ref.Q, q, Rw, backend=used)
        x, u = _riccati.rollout(A, B, K, k, x0, backend=used)
        return LQTSolution(x, u, "recursive", ref, system, Rw, K=K, k=k, P=P, p=p, backend=used)
    if method == "augmented":
        Aa, Ba = augmented_system(system, T)
        Qa = augmented_precision(ref.Q, ref.mu)  # eq. (59)
        Pa, _, Ka, _ = _riccati.riccati(Aa, Ba, Qa, np.zeros((T, n + 1)), Rw, backend=used)  # eq. (61), (63)
        K, k = Ka[:, :, :n], -Ka[:, :, n]  # u = -K~ [x; 1] (eq. 62) = k - K x
        x, u = _riccati.rollout(A, B, K, k, x0, backend=used)
        return _AugmentedSolution(x, u, "augmented", ref, system, Rw, K=K, k=k, P=Pa, backend=used, Ka=Ka)
    raise InputError(f"method must be one of {', '.join(map(repr, METHODS))}; got {method!r}")
