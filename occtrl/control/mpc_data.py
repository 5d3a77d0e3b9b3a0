"""The varying part of the MPC's QP (``P``, ``q``, row offsets), evaluated in numpy.

:class:`~occtrl.control.mpc_qp.MPCQP` defines the QP symbolically; evaluating that CasADi
function costs as much as the QP solve itself at horizon 50 (0.2 ms of 0.7). Only the
precision window, the targets and the measured state change between steps, so the data
are built here from the lifted matrices of eq. (48) (:func:`~occtrl.control.lqt.lifted`),
updating only what changes:

- condensed: ``P = 2 (S^u' Q_s S^u + R_s)`` (eq. 49, scaled commands). When a solve is the
  next step of the same reference, the window moves by one and
  ``H(t+1) = shift(H(t)) + g' Q_{new} g`` with ``g`` the last block row of ``S^u`` (the
  first step's terms leave with ``u_0``): O(N^2 m^2) instead of O(N^3 m^2 n). Each entry is
  then the same sum of terms as built from scratch (no subtraction, no drift).
  ``q = 2 S^u' Q_s (S^x x_0 - mu)``.
- sparse: ``P`` holds ``2 Q_k`` on the state blocks (written in place), ``q = -2 Q_k mu_k``.

In both, ``offset = D x_0`` and the constant parts (``R``, slack penalties) are written
once. The tests compare every output with the symbolic definition.
"""

from __future__ import annotations

import numpy as np

from ..reference import Reference
from .lqt import lifted
from .mpc_qp import MPCQP
from .system import LinearSystem


class QPData:
    """Buffers holding one step's ``P`` (dense (nw, nw), or the upper-triangle values in
    ``qp.P_pattern``'s CSC order), ``q`` (nw,) and ``offset`` (nc,), and their update.

    Args:
        qp: the QP structure.
        system: the system (its lifted matrices are taken once).
        dense: True to fill the dense ``P`` (dense solvers), False for the pattern values.
    """

    def __init__(self, qp: MPCQP, system: LinearSystem, dense: bool) -> None:
        n, m, T, N, nu, nw = qp.n, qp.m, qp.T, qp.N, qp.nu, qp.nw
        self.qp, self.dense = qp, dense
        scale = np.tile(qp.u_scale, N)
        Sx, Su = lifted(system, T)  # eq. (48), shared with lqt
        self.Sx = Sx.toarray().reshape(T, n, n)
        self.Su = (Su.toarray() / scale).reshape(T, n, nu)  # in the scaled commands v
        self._buffers = [np.zeros((nw, nw)), np.zeros((nw, nw))]  # P and the next step's P (condensed shift)
        self.P = self._buffers[0]
        self.q = np.zeros(nw)
        self.offset = np.zeros(qp.nc)
        self._window: tuple[Reference, int] | None = None
        # constant parts: 2 R_s on the command blocks, 2 w2 and w1 on the slacks
        Rs = np.broadcast_to(qp.Rs, (N, m, m))
        blk = np.arange(N)[:, None, None] * m
        self._r_rows = np.broadcast_to(blk + np.arange(m)[None, :, None], (N, m, m)).ravel()
        self._r_cols = np.broadcast_to(blk + np.arange(m)[None, None, :], (N, m, m)).ravel()
        self._r_vals = 2.0 * Rs.ravel()
        # after a shift, block k holds R_{k+1}: per-step weights need R_k - R_{k+1} added
        self._r_shift = None if qp.Rs.ndim == 2 else 2.0 * np.concatenate([Rs[:-1] - Rs[1:], Rs[-1:]]).ravel()
        for P in self._buffers:
            for sl in qp.slacks:
                idx = np.arange(sl.index.start, sl.index.stop)
                P[idx, idx] = 2.0 * sl.w2
            if not qp.condensed:
                P[self._r_rows, self._r_cols] = self._r_vals
        for sl in qp.slacks:
            self.q[sl.index] = sl.w1
        if not qp.condensed:
            k = nu + (np.arange(N)[:, None, None] * n)
            self._x_rows = np.broadcast_to(k + np.arange(n)[None, :, None], (N, n, n)).ravel()
            self._x_cols = np.broadcast_to(k + np.arange(n)[None, None, :], (N, n, n)).ravel()
        self._Sx_all, self._Su_all = self.Sx.reshape(-1, n), self.Su.reshape(-1, nu)  # (T n, .)
        self._Su2T = np.ascontiguousarray(2.0 * self.Su[1:].reshape(-1, nu).T)  # 2 S^u' on x_1 .. x_N
        self._free = np.zeros(T * n)
        self._outer = np.empty((nu, nu)) if qp.condensed else None
        Pu = qp.P_pattern.tocoo()  # CSC order: by column, then row
        order = np.lexsort((Pu.row, Pu.col))
        self._pat_rows, self._pat_cols = Pu.row[order], Pu.col[order]
        self.Px = self.P[self._pat_rows, self._pat_cols]

    def reset(self) -> None:
        """Forget the window (the next update rebuilds from scratch)."""
        self._window = None

    def states(self, v: np.ndarray) -> np.ndarray:
        """Predicted states (T, n) of eq. (48), ``S^x x0 + S^u v``, for scaled commands ``v``
        (nu,) and the ``x0`` of the last :meth:`update`."""
        return (self._free + self._Su_all @ v).reshape(self.qp.T, self.qp.n)

    def update(self, x0: np.ndarray, reference: Reference, t: int) -> None:
        """Fill ``P``/``Px``, ``q`` and ``offset`` for state ``x0`` at reference step ``t``
        (the window repeats the reference's last step past its end)."""
        qp = self.qp
        if t + qp.T <= reference.T:  # window steps 1 .. N (x_0's term is a constant)
            Q, mu = reference.Q[t + 1 : t + qp.T], reference.mu[t + 1 : t + qp.T]
        else:
            idx = np.minimum(np.arange(t + 1, t + qp.T), reference.T - 1)
            Q, mu = reference.Q[idx], reference.mu[idx]
        if qp.nc:
            np.matmul(qp.D, x0, out=self.offset)
        np.matmul(self._Sx_all, x0, out=self._free)  # S^x x0: the free motion
        if qp.condensed:
            self._condensed(reference, t, Q)
            err = self._free[qp.n :].reshape(-1, qp.n) - mu
            np.matmul(self._Su2T, np.matmul(Q, err[:, :, None]).ravel(), out=self.q[: qp.nu])
        else:
            self.P[self._x_rows, self._x_cols] = 2.0 * Q.ravel()
            self.q[qp.x_slice] = -2.0 * np.matmul(Q, mu[:, :, None]).ravel()
        if not self.dense:
            self.Px[:] = self.P[self._pat_rows, self._pat_cols]

    def _condensed(self, reference: Reference, t: int, Q: np.ndarray) -> None:
        """``P[:nu, :nu] = 2 (S^u' Q_s S^u + R_s)``: shifted from the last step's when the
        window moved by one step of the same reference, else from scratch."""
        nu, m = self.qp.nu, self.qp.m
        last = self._window
        self._window = (reference, t)
        if last is not None and last[0] is reference and t == last[1]:
            return
        if last is not None and last[0] is reference and t == last[1] + 1:  # the window moved by one step
            g = self.Su[-1]  # x_N's row of S^u: the only new term, 2 g' Q_new g
            new = np.matmul(g.T, 2.0 * (Q[-1] @ g), out=self._outer)
            if self._r_shift is None:
                new[nu - m :, nu - m :] += self._r_vals[-m * m :].reshape(m, m)
            old, P = self._buffers
            if self.qp.nw == nu:  # P(t+1)[i, j] = P(t)[i+m, j+m] + new: one contiguous pass over the flat buffer
                L, s = (nu - m) * nu - m, m * (nu + 1)
                np.add(old.reshape(-1)[s : s + L], new.reshape(-1)[:L], out=P.reshape(-1)[:L])  # u_0's terms leave
                P[:, nu - m :] = new[:, nu - m :]  # (also overwrites what the flat pass wrapped into them)
            else:
                np.add(old[m:nu, m:nu], new[: nu - m, : nu - m], out=P[: nu - m, : nu - m])
                P[: nu - m, nu - m : nu] = new[: nu - m, nu - m :]
            P[nu - m : nu, :nu] = new[nu - m :]
            if self._r_shift is not None:
                P[self._r_rows, self._r_cols] += self._r_shift
            self._buffers.reverse()
            self.P = P
            return
        P = self.P[:nu, :nu]
        np.matmul(self._Su2T, np.matmul(Q, self.Su[1:]).reshape(-1, nu), out=P)
        P[self._r_rows, self._r_cols] += self._r_vals
