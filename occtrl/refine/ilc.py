"""Iterative learning control (chapter section 4.3, eq. 66-70).

A trial is T steps of a repeated task; after trial i the feedforward command is updated
from that trial's error ``e_i = y_d - y_i``. With a plant of relative degree r (the input
at step t first shows in the output at step t + r), the error used is shifted by r:
``e_i(t + r)``; the last r steps of the command are held.
"""

from __future__ import annotations

import warnings

import numpy as np

from .._validation import as_array, check_finite
from ..exceptions import InputError


def square_gain(g: float | np.ndarray, m: int, name: str) -> np.ndarray:
    """A learning gain as an (m, m) matrix from a scalar or a matrix."""
    G = np.asarray(g, dtype=float)
    G = G * np.eye(m) if G.ndim == 0 else G
    if G.shape != (m, m):
        raise InputError(f"{name}: expected a scalar or ({m}, {m}), got {G.shape}")
    return G


class ILC:
    """P-, PD-type ILC with forgetting factor (eq. 66-68).

    ``u_{i+1}(t) = u_0(t) + k_f (u_i(t) - u_0(t)) + L_p e_i(t+r) + L_d (e_i(t+r) - e_i(t+r-1))``

    Args:
        n_steps: steps per trial T.
        n_inputs: dimension of the command m (the error has the same dimension: a square
            ILC, e.g. joint torques for joint errors).
        gain_p: learning gain k_l / L_p: scalar or (m, m).
        gain_d: derivative gain k_ld / L_d (PD-type, eq. 67): scalar or (m, m).
        forgetting: k_f in (0, 1] (eq. 68); 1 means no forgetting.
        shift: relative degree r of the plant, in steps (>= 0).
        u0: the initial (trial 0) command (T, m); zeros by default.

    Attributes:
        u: the current feedforward command (T, m); ``errors``: error norms per trial.
    """

    def __init__(
        self,
        n_steps: int,
        n_inputs: int,
        gain_p: float | np.ndarray = 1.0,
        gain_d: float | np.ndarray = 0.0,
        forgetting: float = 1.0,
        shift: int = 1,
        u0: np.ndarray | None = None,
    ) -> None:
        if int(n_steps) != n_steps or n_steps < 2:
            raise InputError(f"n_steps must be an integer >= 2, got {n_steps}")
        if not 0.0 < forgetting <= 1.0:
            raise InputError(f"forgetting factor must be in (0, 1], got {forgetting}")
        if int(shift) != shift or shift < 0:
            raise InputError(f"shift must be a non-negative integer, got {shift}")
        self.T, self.m, self.kf, self.shift = int(n_steps), int(n_inputs), float(forgetting), int(shift)
        self.Lp = square_gain(gain_p, self.m, "gain_p")
        self.Ld = square_gain(gain_d, self.m, "gain_d")
        self.u0 = np.zeros((self.T, self.m)) if u0 is None else self._traj(u0, "u0")
        self.u = self.u0.copy()
        self.errors: list[float] = []

    def _traj(self, x: np.ndarray, name: str) -> np.ndarray:
        a = as_array(x, name)
        if a.ndim == 1 and self.m == 1:
            a = a[:, None]
        if a.shape != (self.T, self.m):
            raise InputError(f"{name}: expected ({self.T}, {self.m}), got {a.shape}")
        check_finite(a, name)
        return a

    def update(self, error: np.ndarray) -> np.ndarray:
        """Learn from one trial's error (T, m) and return the next command (T, m)."""
        e = self._traj(error, "error")
        self.errors.append(float(np.linalg.norm(e)))
        r = self.shift
        es = np.zeros_like(e)
        es[: self.T - r] = e[r:]  # e_i(t + r)
        de = np.diff(np.vstack([e[r - 1 : r] if r > 0 else np.zeros((1, self.m)), es[: self.T - r]]), axis=0)
        step = np.zeros_like(e)
        step[: self.T - r] = es[: self.T - r] @ self.Lp.T + de @ self.Ld.T
        self.u = self.u0 + self.kf * (self.u - self.u0) + step  # eq. 66-68
        if r:
            self.u[self.T - r :] = self.u[self.T - r - 1]
        return self.u.copy()

    def convergence_factor(self, markov: np.ndarray | float) -> float:
        """``rho(k_f I - (L_p + L_d) D)`` for the plant's first Markov parameter D (m, m)
        (``C A^{r-1} B`` of a discrete plant): eq. 69 in matrix form. ILC converges when it
        is below one; a value >= 1 warns."""
        D = np.asarray(markov, dtype=float)
        D = D * np.eye(self.m) if D.ndim == 0 else D
        M = self.kf * np.eye(self.m) - (self.Lp + self.Ld) @ D
        rho = float(np.max(np.abs(np.linalg.eigvals(M))))
        if rho >= 1.0:
            warnings.warn(f"ILC convergence condition |k_f - k_l d| < 1 (eq. 69) is broken: {rho:.3g} >= 1", RuntimeWarning, stacklevel=2)
        return rho


def lifted_markov(A: np.ndarray, B: np.ndarray, C: np.ndarray, T: int, shift: int = 1) -> np.ndarray:
    """Lifted input-output matrix G (T p, T m) of ``x+ = A x + B u, y = C x`` from u(t) to
    y(t + shift): block (i, j) = ``C A^(i - j + shift - 1) B`` for i >= j. The error of a
    P-type ILC contracts in norm every trial iff ``||I - L G|| < 1``."""
    n, m = B.shape
    p = C.shape[0]
    G = np.zeros((T * p, T * m))
    Ak = np.linalg.matrix_power(A, shift - 1) if shift > 0 else np.eye(n)
    blocks = []
    for _ in range(T):
        blocks.append(C @ Ak @ B)
        Ak = A @ Ak
    for i in range(T):
        for j in range(i + 1):
            G[i * p : (i + 1) * p, j * m : (j + 1) * m] = blocks[i - j]
    return G
