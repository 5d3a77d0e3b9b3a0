"""Linear quadratic tracking (LQT) of a :class:`~occtrl.reference.Reference` (chapter eq. 46-63).

For a discrete linear system ``x_{t+1} = A_t x_t + B_t u_t`` (eq. 46) and a reference
``(mu_t, Q_t)``, ``t = 0 .. T-1``, the controls ``u_0 .. u_{T-2}`` minimize (eq. 47)::

    c = sum_{t=0}^{T-1} (mu_t - x_t)' Q_t (mu_t - x_t) + sum_{t=0}^{T-2} u_t' R_t u_t

with ``x_0`` given (its term is a constant). Three solvers give the same trajectory:

* ``"recursive"`` (eq. 53-57): backward Riccati pass with feedforward, then a forward
  rollout of the time-varying affine policy ``u_t = k_t - K_t x_t``. O(T) time and memory;
  the loop runs in a compiled kernel (see :mod:`occtrl.control._riccati`).
  The recursion is carried in square-root information form (orthogonal reductions of a
  factor of ``P_t``, never a difference of large terms), accurate on stiff references.
* ``"batch"`` (eq. 48-52): the whole horizon at once, as one banded LU of the sparse
  optimality system with iterative refinement (:mod:`occtrl.control.banded_kkt`): O(T)
  instead of the dense ``(S^u' Q S^u + R)^{-1}``. The factorization is kept for the
  covariances of eq. (52), :meth:`LQTSolution.sample`, and exact re-solves from new starts.
* ``"augmented"`` (eq. 58-63): regulation of ``[x; 1]`` with the augmented precision of
  eq. (59), by the Riccati recursion without feedforward term (eq. 61-63).

A solution is a controller: ``u = sol(t, x)`` is the feedback command at step ``t``.

Example::

    sys = oc.control.Integrator(dim=2, order=2, dt=0.01)       # state [x, dx], n = 4
    sol = oc.control.lqt(sys, ref, R=1e-3, x0=np.zeros(4))     # ref: Reference over n = 4
    sol.x, sol.u, sol.K                                        # (T, 4), (T-1, 2), (T-1, 2, 4)
    x, u = sol.rollout(x0 + 0.1)                               # perturbed start, same gains
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import scipy.sparse

from .._validation import as_array, check_finite
from ..exceptions import InputError
from ..reference import Reference
from . import _riccati
from .banded_kkt import BandedKKT
from .lqt_solution import LQTSolution
from .system import Integrator, LinearSystem, compact_matrices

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


def augmented_factor(W: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Factor ``W~ = [[W, -W mu], [0, 0]]`` of eq. (59)'s precision without its constant.

    ``W~' W~ = Q~ - e e'`` (``e`` the last unit vector): the same quadratic on ``[x; 1]`` up
    to the constant 1, which does not change the policy. Built from ``W`` (``W' W = Q``) and
    ``w = W mu``, it gives the augmented Riccati pass ``Q~`` without forming
    ``1 + mu' Q mu`` (whose 1 is lost to rounding once ``mu' Q mu`` exceeds ~1e16).

    Args:
        W: (T, n, n); w: (T, n).
    """
    T, n = w.shape
    Wa = np.zeros((T, n + 1, n + 1))
    Wa[:, :n, :n] = W
    Wa[:, :n, n] = -w
    return Wa


def augmented_system(system: LinearSystem, T: int) -> tuple[np.ndarray, np.ndarray]:
    """``A~ = blkdiag(A, 1)`` and ``B~ = [B; 0]`` of eq. (58), constant or stacked (T-1, ...)."""
    n, m = system.n, system.m
    A, B = compact_matrices(system, T)
    lead = A.shape[:-2]
    Aa = np.zeros((*lead, n + 1, n + 1))
    Aa[..., :n, :n] = A
    Aa[..., n, n] = 1.0
    Ba = np.zeros((*lead, n + 1, m))
    Ba[..., :n, :] = B
    return Aa, Ba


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
        kkt = BandedKKT(system, ref, Rw)
        x, u = kkt.solve(x0[None], ref)
        return LQTSolution(x, u, "batch", ref, system, Rw, backend="banded", kkt=kkt)
    if method not in METHODS:
        raise InputError(f"method must be one of {', '.join(map(repr, METHODS))}; got {method!r}")
    used = "numpy" if _riccati._pick(backend) is None else "c"  # raises on a bad or unavailable backend
    A, B = compact_matrices(system, T)
    Rh = _riccati.control_factor(Rw)
    W = _riccati.psd_factor(ref.Q, backend=used)  # W_t' W_t = Q_t
    w = np.einsum("tij,tj->ti", W, ref.mu)
    if method == "recursive":
        P, p, K, k = _riccati.riccati(A, B, W, w, Rh, backend=used)  # eq. (53)-(57)
        x, u = _riccati.rollout(A, B, K, k, x0, backend=used)
        return LQTSolution(x, u, "recursive", ref, system, Rw, K=K, k=k, P=P, p=p, backend=used)
    Aa, Ba = augmented_system(system, T)
    Pa, _, Ka, _ = _riccati.riccati(Aa, Ba, augmented_factor(W, w), np.zeros((T, n + 1)), Rh, backend=used, affine=True)  # eq. (61), (63)
    K, k = Ka[:, :, :n], -Ka[:, :, n]  # u = -K~ [x; 1] (eq. 62) = k - K x
    x, u = _riccati.rollout(A, B, K, k, x0, backend=used)
    return LQTSolution(x, u, "augmented", ref, system, Rw, K=K, k=k, P=Pa, backend=used, K_augmented=Ka)
