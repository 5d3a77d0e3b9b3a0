"""Discrete linear systems ``x_{t+1} = A_t x_t + B_t u_t`` (chapter eq. 46).

``LinearSystem`` holds constant or time-varying matrices; ``Integrator`` is the
D-dimensional multi-integrator of any order, discretized exactly.
"""

from __future__ import annotations

from math import factorial

import numpy as np
import scipy.linalg

from .._validation import as_array, check_count, check_finite, check_real, finite_array
from ..exceptions import InputError


class LinearSystem:
    """A discrete linear system, time-invariant or time-varying.

    Args:
        A: state matrix (n, n), or a sequence (T-1, n, n) for a time-varying system.
        B: input matrix (n, m), or (T-1, n, m).
        dt: sampling time in seconds (informative; the matrices are already discrete).

    Attributes:
        n: state dimension; m: input dimension.
    """

    def __init__(self, A: np.ndarray, B: np.ndarray, dt: float | None = None) -> None:
        A = finite_array(A, "A")
        B = finite_array(B, "B")
        if A.ndim not in (2, 3) or A.shape[-1] != A.shape[-2]:
            raise InputError(f"A: expected (n, n) or (T-1, n, n), got {A.shape}")
        if B.ndim != A.ndim or B.shape[-2] != A.shape[-1]:
            raise InputError(f"B: shape {B.shape} does not match A {A.shape}")
        if A.ndim == 3 and A.shape[0] != B.shape[0]:
            raise InputError(f"A has {A.shape[0]} steps but B has {B.shape[0]}")
        A.setflags(write=False)
        B.setflags(write=False)
        self._A, self._B, self.dt = A, B, None if dt is None else check_real(dt, "LinearSystem: dt (s)", strict=True)

    # time-invariant systems expose A, B directly; time-varying ones per step
    @property
    def time_varying(self) -> bool:
        """True when A and B are given per step."""
        return self._A.ndim == 3

    @property
    def A(self) -> np.ndarray:
        """State matrix (n, n), or (T-1, n, n) when time-varying."""
        return self._A

    @property
    def B(self) -> np.ndarray:
        """Input matrix (n, m), or (T-1, n, m) when time-varying."""
        return self._B

    @property
    def n(self) -> int:
        return self._A.shape[-1]

    @property
    def m(self) -> int:
        return self._B.shape[-1]

    def At(self, t: int) -> np.ndarray:
        """State matrix at step ``t``."""
        return self._A[t] if self.time_varying else self._A

    def Bt(self, t: int) -> np.ndarray:
        """Input matrix at step ``t``."""
        return self._B[t] if self.time_varying else self._B

    def matrices(self, T: int) -> tuple[np.ndarray, np.ndarray]:
        """Stacked ``A_t`` (T-1, n, n) and ``B_t`` (T-1, n, m) for a horizon of T steps."""
        if self.time_varying:
            if self._A.shape[0] < T - 1:
                raise InputError(f"time-varying system has {self._A.shape[0]} steps, horizon needs {T - 1}")
            return self._A[: T - 1], self._B[: T - 1]
        return (np.broadcast_to(self._A, (T - 1, self.n, self.n)), np.broadcast_to(self._B, (T - 1, self.n, self.m)))

    def simulate(self, x0: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Roll out ``x_{t+1} = A_t x_t + B_t u_t``.

        Args:
            x0: initial state (n,).
            u: controls (T-1, m).

        Returns:
            states (T, n), ``x[0] = x0``.
        """
        x0 = finite_array(x0, "x0", ndim=1)
        u = as_array(u, "u", ndim=2)
        check_finite(u, "u")
        if x0.shape != (self.n,):
            raise InputError(f"x0: expected ({self.n},), got {x0.shape}")
        if u.shape[1] != self.m:
            raise InputError(f"u: expected (T-1, {self.m}), got {u.shape}")
        A, B = self.matrices(u.shape[0] + 1)
        x = np.empty((u.shape[0] + 1, self.n))
        x[0] = x0
        for t in range(u.shape[0]):
            x[t + 1] = A[t] @ x[t] + B[t] @ u[t]
        return x

    @classmethod
    def from_continuous(cls, Ac: np.ndarray, Bc: np.ndarray, dt: float, method: str = "zoh") -> LinearSystem:
        """Discretize ``dx/dt = Ac x + Bc u``.

        Args:
            method: ``"zoh"`` (exact with zero-order hold, by the matrix exponential of the
                block matrix ``[[Ac, Bc], [0, 0]]``) or ``"euler"`` (``I + dt Ac``, ``dt Bc``).
        """
        Ac = finite_array(Ac, "Ac", ndim=2)
        Bc = finite_array(Bc, "Bc", ndim=2)
        n, m = Bc.shape
        if Ac.shape != (n, n):
            raise InputError(f"Ac: expected ({n}, {n}), got {Ac.shape}")
        if not dt > 0:
            raise InputError(f"dt must be positive, got {dt}")
        if method == "zoh":
            M = np.zeros((n + m, n + m))
            M[:n, :n], M[:n, n:] = Ac, Bc
            E = scipy.linalg.expm(M * dt)
            return cls(E[:n, :n], E[:n, n:], dt)
        if method == "euler":
            return cls(np.eye(n) + dt * Ac, dt * Bc, dt)
        raise InputError(f"method must be 'zoh' or 'euler', got {method!r}")

    def __repr__(self) -> str:
        tv = f", T-1={self._A.shape[0]}" if self.time_varying else ""
        return f"{type(self).__name__}(n={self.n}, m={self.m}, dt={self.dt}{tv})"


def compact_matrices(system: LinearSystem, T: int) -> tuple[np.ndarray, np.ndarray]:
    """``A`` (n, n) and ``B`` (n, m) of a time-invariant system (no broadcast copies), else
    the stacks (T-1, n, n) and (T-1, n, m) for a horizon of T steps."""
    return system.matrices(T) if system.time_varying else (system.A, system.B)


class Integrator(LinearSystem):
    """D-dimensional multi-integrator of order ``order``, exactly discretized.

    The state is ``[x, dx, ..., d^{order-1}x]`` (n = dim * order) and the input is the
    ``order``-th derivative (m = dim). With ``a_ij = dt^(j-i) / (j-i)!`` for ``j >= i``,
    ``A = A1 ⊗ I_D`` and ``B = B1 ⊗ I_D`` (chapter section 4.1).

    Args:
        dim: number of spatial dimensions D.
        order: 1 (velocity control), 2 (acceleration control), ...
        dt: time step in seconds.
    """

    def __init__(self, dim: int, order: int = 2, dt: float = 0.01) -> None:
        dim, order = check_count(dim, "Integrator: dim", maximum=1000), check_count(order, "Integrator: order", maximum=20)
        dt = check_real(dt, "Integrator: dt (s)", strict=True)
        try:
            dt**order  # the input column's first entry
        except OverflowError:
            raise InputError(f"Integrator: dt={dt:g} s: dt^{order} leaves the float64 range") from None
        A1 = np.zeros((order, order))
        for i in range(order):
            for j in range(i, order):
                A1[i, j] = dt ** (j - i) / factorial(j - i)
        B1 = np.array([dt ** (order - i) / factorial(order - i) for i in range(order)])[:, None]
        eye = np.eye(dim)
        super().__init__(np.kron(A1, eye), np.kron(B1, eye), dt)
        self.dim, self.order = dim, order

    def position_dims(self) -> list[int]:
        """State indices of the positions (the first ``dim`` entries)."""
        return list(range(self.dim))

    def __repr__(self) -> str:
        return f"Integrator(dim={self.dim}, order={self.order}, dt={self.dt})"
