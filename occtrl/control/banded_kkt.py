"""The batch LQT solver (eq. 48-52) as one banded LU of the optimality (KKT) system.

Eq. (50) is the reduced (condensed) form of the optimality conditions of the tracking
problem with states as variables. Ordered by time step, that sparse KKT system is banded
(bandwidth ``2n + m - 1``), so one banded LU factorization solves it in O(T) instead of
the dense ``(S^u' Q S^u + R)^{-1}``. The factorization is kept for the covariances of
eq. (52), sampling, and exact re-solves from new starts.

Stiff references (``Q ~ 1e10`` beside ``R ~ 1e-8``) make the KKT matrix badly scaled:
LU with partial pivoting then loses up to all the digits of the commands (measured
against a 60-digit solution: relative errors up to 0.5). Each solve is therefore followed
by iterative refinement (residual in double precision against the kept band, correction
by the same factors), which restores them (1e-16 relative on the same cases); when the
corrections do not become small the solution is reported with a ConvergenceWarning.
"""

from __future__ import annotations

import warnings
from functools import lru_cache

import numpy as np
import scipy.linalg

from ..exceptions import ConvergenceWarning, SolverError
from ..reference import Reference
from .system import LinearSystem

#: Iterative refinement: corrections until the last one changes the trajectory (the x and
#: u entries, max norm) by less than ``REFINE_TOL`` relative, at most ``REFINE_STEPS``; a
#: last correction above ``REFINE_WARN`` is reported. (A componentwise backward error, as
#: LAPACK's ``dgerfs`` uses, stays at 1 on the exact-zero rows of free steps whose
#: multipliers carry 1e-48 of noise: it cannot tell these harmless rows from bad ones.)
REFINE_STEPS, REFINE_TOL, REFINE_WARN = 4, 1e-10, 1e-8


@lru_cache(maxsize=32)
def kkt_pattern(T: int, n: int, m: int) -> tuple[np.ndarray, int]:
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


def band_matvec(band: np.ndarray, ku: int, Z: np.ndarray) -> np.ndarray:
    """``A Z`` for a square ``A`` in BLAS band storage ``band[ku + i - j, j] = A[i, j]``, Z (N, c)."""
    N = band.shape[1]
    kl = band.shape[0] - 1 - ku
    if Z.shape[1] == 1 and N >= kl + ku + 1:  # (scipy's wrapper requires the latter)
        return scipy.linalg.blas.dgbmv(N, N, kl, ku, 1.0, band, Z[:, 0])[:, None]
    out = np.zeros_like(Z)
    for r in range(band.shape[0]):
        s = ku - r  # column offset j - i of this diagonal
        if s >= 0:
            out[: N - s] += band[r, s:, None] * Z[s:]
        else:
            out[-s:] += band[r, : N + s, None] * Z[: N + s]
    return out


class BandedKKT:
    """Banded LU of the LQT optimality system, kept for re-solves and eq. (52).

    Args:
        system: the linear system (constant or time-varying).
        ref: the Reference over the state (T steps).
        R: control weights (m, m) or (T-1, m, m), validated.
    """

    def __init__(self, system: LinearSystem, ref: Reference, R: np.ndarray) -> None:
        T, n, m = ref.T, system.n, system.m
        A, B = system.matrices(T)
        Rs = np.broadcast_to(R, (T - 1, m, m))
        flat, b = kkt_pattern(T, n, m)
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
        self.band = np.asfortranarray(ab[kl:])  # the matrix itself (a copy), for the refinement
        lu, piv, info = scipy.linalg.lapack.dgbtrf(ab, kl, ku, overwrite_ab=True)
        if info != 0:
            raise SolverError(f"batch LQT: the KKT matrix is singular (LAPACK dgbtrf info={info})")
        self.lu, self.piv, self.kl, self.ku, self.b, self.N = lu, piv, kl, ku, b, N
        self.T, self.n, self.m = T, n, m
        o = np.arange(T) * b
        self._xu = (o[:, None] + n + np.arange(n + m)).reshape(-1)[: T * (n + m) - m]  # x_t, u_t entries of z
        self.correction = float("nan")  # relative size of the last refinement correction

    def _lu_solve(self, rhs: np.ndarray) -> np.ndarray:
        z, info = scipy.linalg.lapack.dgbtrs(self.lu, self.kl, self.ku, rhs, self.piv)
        if info != 0:
            raise SolverError(f"batch LQT: LAPACK dgbtrs info={info}")
        return z

    def _solve(self, rhs: np.ndarray) -> np.ndarray:
        """``K^-1 rhs`` (N, c) with iterative refinement (see :data:`REFINE_STEPS`)."""
        z = self._lu_solve(rhs)
        self.correction = 0.0
        for _ in range(REFINE_STEPS):
            dz = self._lu_solve(rhs - band_matvec(self.band, self.ku, z))
            z += dz
            scale = np.abs(z[self._xu]).max(initial=0.0)
            self.correction = float(np.abs(dz[self._xu]).max(initial=0.0) / scale) if scale > 0 else 0.0
            if self.correction <= REFINE_TOL or not np.isfinite(self.correction):
                break
        if not np.isfinite(z).all():
            raise SolverError("batch LQT: the KKT solve overflowed (the problem is too ill-conditioned for it); use method='recursive'")
        if self.correction > REFINE_WARN:
            warnings.warn(
                f"batch LQT: the KKT system is too ill-conditioned for double precision (the last refinement "
                f"changed the trajectory by {self.correction:.1e} relative); compare with method='recursive'",
                ConvergenceWarning,
                stacklevel=4,
            )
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
