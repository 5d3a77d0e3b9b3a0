"""The MPC's QP of one horizon shape, defined symbolically in CasADi.

For the window ``k = 0 .. T-1`` (``N = T-1`` commands) of :class:`~occtrl.control.mpc.MPC`::

    min_w  1/2 w' P w + q' w    s.t.  lc0 - D x0 <= C w <= uc0 - D x0,   lw <= w <= uw

with ``1/2 w'Pw + q'w`` the cost of eq. (47) over the window (the ``x_0`` term is a constant)
plus the slack penalties. ``P`` and ``q`` depend on the parameters ``p = [x0, mu_window,
Q_window]``; ``C``, the bounds and ``D`` are constant. Two forms:

- condensed: ``w = [v, slacks]``, the states eliminated through eq. (48);
- sparse: ``w = [v, x_1 .. x_N, slacks]`` with the dynamics (eq. 46) as equality rows.

The commands are scaled inside the QP, ``v_k = c * u_k`` with ``c`` the column norms of
``B``: without it the sparse form is so badly conditioned at small ``dt`` that OSQP hits its
iteration limit on plain velocity-limited tracking. Plans and bounds are in command units.

:class:`MPCQP` keeps the constant parts and the index maps (warm-start shift, slacks,
stage structure); its :attr:`MPCQP.function` ``p -> (P, q, offset)`` is the definition of
the varying parts, which :mod:`occtrl.control.mpc_data` evaluates incrementally in numpy
(tests check that both agree).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import casadi as ca
import numpy as np
import scipy.sparse as sp

from ..exceptions import InputError
from .linear_constraint import LinearConstraint


@dataclass
class _Rows:
    """Constraint rows as they are built: expressions, bounds, and tags for the maps."""

    exprs: list[ca.SX] = field(default_factory=list)
    lower: list[np.ndarray] = field(default_factory=list)
    upper: list[np.ndarray] = field(default_factory=list)
    tags: list[tuple[int, int, int]] = field(default_factory=list)  # (group, step, size): warm-start shift
    stages: list[tuple[int, int, int]] = field(default_factory=list)  # (stage k, 0 dynamics | 1 inequality, size)

    def add(self, expr: ca.SX, lo: np.ndarray, hi: np.ndarray, group: int, step: int, stage: int, kind: int) -> None:
        self.exprs.append(expr)
        self.lower.append(lo)
        self.upper.append(hi)
        self.tags.append((group, step, len(lo)))
        self.stages.append((stage, kind, len(lo)))


@dataclass(frozen=True)
class Slack:
    """One soft constraint's slacks: variables ``w[slice]``, cost ``w1 s + w2 s^2`` each."""

    name: str
    index: slice
    w1: float
    w2: float


class MPCQP:
    """The QP of one horizon shape (built once; see the module docstring).

    Args:
        A, B: the time-invariant system (n, n), (n, m).
        T: window length (T states, T-1 commands).
        R: control weights (m, m) or per window step (T-1, m, m), unscaled.
        u_min, u_max: command bounds (m,), ``±inf`` for none.
        constraints: the general rows (state bounds included).
        condensed: eliminate the states (True) or keep them as variables.

    Attributes:
        n, m, T, N, nu, nw, nc: sizes (``nu = N m`` command variables, ``nw`` variables,
            ``nc`` rows of ``C``).
        u_scale: ``c`` (m,), ``v = c u``.
        Bs, Rs: ``B / c`` and ``R / (c c')`` (the scaled system and weights).
        C: rows (nc, nw), CSC; lc0, uc0: their bounds before the ``D x0`` shift.
        D: (nc, n), the rows' dependence on the measured state.
        lw, uw: simple bounds (nw,).
        P_pattern: upper triangle of the Hessian's sparsity (CSC).
        slacks: the soft constraints' slack variables.
        shift_w, shift_c: warm-start maps (variables, rows) shifting a plan by one step.
        x_slice: the states in ``w`` (sparse form) or None.
        structure: HPIPM's stage layout of the sparse form without slacks, else None.
        groups: names of the constraint groups, in row order.
    """

    def __init__(self, A: np.ndarray, B: np.ndarray, T: int, R: np.ndarray, u_min: np.ndarray, u_max: np.ndarray,
                 constraints: list[LinearConstraint], condensed: bool) -> None:  # fmt: skip
        n, m = B.shape
        self.n, self.m, self.T, self.N, self.condensed = n, m, T, T - 1, condensed
        c = np.linalg.norm(B, axis=0)
        self.u_scale = np.where(c > 0, c, 1.0)
        self.A, self.Bs = np.asarray(A, float), B / self.u_scale
        self.Rs = R / np.multiply.outer(self.u_scale, self.u_scale)  # (m, m) or (T-1, m, m)
        self.nu = self.N * m
        self._x0 = ca.SX.sym("x0", n)
        self._mu = ca.SX.sym("mu", n, T)  # column k = target of window step k
        self._Q = ca.SX.sym("Q", n * n, T)  # column k = Q_k (symmetric: row/column-major agree)
        self._U = ca.SX.sym("v", m, self.N)
        self._X = None if condensed else ca.SX.sym("x", n, self.N)
        self._xs = _predicted_states(self.A, self.Bs, self._x0, self._U, self._X)
        rows = _Rows()
        if not condensed:
            _dynamics_rows(rows, self.A, self.Bs, self._xs, self._U)
        blocks = [(self._U, self.N)] + ([] if condensed else [(self._X, self.N)])
        self.groups, slack_syms = _constraint_rows(rows, constraints, self._xs, self._U, self.u_scale, blocks)
        self._w = ca.vertcat(*[ca.vec(b) for b, _ in blocks])
        self.nw = self._w.numel()
        self._rows_to_matrices(rows)
        self._bounds_and_slacks(u_min * self.u_scale, u_max * self.u_scale, blocks, slack_syms)
        self.shift_w = _shift_index([(b.size1(), steps) for b, steps in blocks])
        self.shift_c = _shift_rows(rows.tags)
        self.x_slice = None if condensed else slice(self.nu, self.nu + self.N * n)
        self.structure = None if condensed or self.slacks else _stage_structure(self.N, n, m, rows.stages)
        self.P_pattern = self._hessian_pattern()

    # ------------------------------------------------------------------ construction
    def _rows_to_matrices(self, rows: _Rows) -> None:
        g = ca.vertcat(*rows.exprs) if rows.exprs else ca.SX(0, 1)
        self.nc = g.numel()
        Cs = ca.jacobian(g, self._w)
        if ca.depends_on(Cs, ca.vertcat(self._x0, ca.vec(self._mu), ca.vec(self._Q))):
            raise InputError("MPC: constraint matrix depends on the parameters (time-varying system?)")
        self.C = _to_scipy(ca.DM(ca.Function("C", [], [Cs])()["o0"]), self.nc, self.nw)
        self._offset = ca.substitute(g, self._w, ca.DM.zeros(self.nw))
        D = ca.Function("D", [], [ca.densify(ca.jacobian(self._offset, self._x0))])()["o0"]
        self.D = np.array(D, dtype=float).reshape(self.nc, self.n)
        self.lc0 = np.concatenate(rows.lower) if rows.lower else np.zeros(0)
        self.uc0 = np.concatenate(rows.upper) if rows.upper else np.zeros(0)
        self._g = g

    def _bounds_and_slacks(self, v_min: np.ndarray, v_max: np.ndarray, blocks: list, slack_syms: list) -> None:
        """Command box on ``v``, ``s >= 0`` on the slacks, and where each soft group's slacks sit."""
        self.lw, self.uw = np.full(self.nw, -np.inf), np.full(self.nw, np.inf)
        self.lw[: self.nu], self.uw[: self.nu] = np.tile(v_min, self.N), np.tile(v_max, self.N)
        start = sum(b.numel() for b, _ in blocks[: len(blocks) - len(slack_syms)])
        self.slacks: list[Slack] = []
        for name, S, (w1, w2) in slack_syms:
            self.slacks.append(Slack(name, slice(start, start + S.numel()), w1, w2))
            self.lw[start : start + S.numel()] = 0.0
            start += S.numel()

    def _hessian_pattern(self) -> sp.csc_matrix:
        """Upper-triangle sparsity of ``P``: dense over the commands (condensed) or block
        diagonal (sparse), diagonal over the slacks; taken from the symbolic Hessian."""
        if self.condensed:
            mask = np.zeros((self.nw, self.nw), bool)
            mask[: self.nu, : self.nu] = True
            for s in self.slacks:
                idx = np.arange(s.index.start, s.index.stop)
                mask[idx, idx] = True
            P = sp.csc_matrix(np.triu(mask).astype(float))
        else:
            P = _pattern_to_scipy(ca.triu(ca.SX(self._hessian)).sparsity())
        P.sort_indices()
        return P

    # ------------------------------------------------------------------ the definition
    @cached_property
    def _cost(self) -> ca.SX:
        """Eq. (47) over the window (k >= 1) plus the slack penalties, in the scaled commands."""
        J = 0
        for k in range(1, self.T):
            e = self._xs[k] - self._mu[:, k]
            J += ca.dot(e, ca.mtimes(ca.reshape(self._Q[:, k], self.n, self.n), e))
        for k in range(self.N):
            Rk = ca.DM(self.Rs[k] if self.Rs.ndim == 3 else self.Rs)
            J += ca.dot(self._U[:, k], ca.mtimes(Rk, self._U[:, k]))
        for s in self.slacks:
            sv = self._w[s.index.start : s.index.stop]
            J += s.w1 * ca.sum1(sv) + s.w2 * ca.sumsqr(sv)
        return J

    @cached_property
    def _hessian(self) -> ca.SX:
        return ca.hessian(self._cost, self._w)[0]

    @cached_property
    def function(self) -> ca.Function:
        """``p = [x0, vec(mu_window), vec(Q_window)] -> (P, q, offset)`` with ``P`` dense (nw, nw).

        Built on first use (the condensed Hessian's graph grows as ``T^2``)."""
        p = ca.vertcat(self._x0, ca.vec(self._mu), ca.vec(self._Q))
        q = ca.substitute(ca.gradient(self._cost, self._w), self._w, ca.DM.zeros(self.nw))
        return ca.Function("mpc_qp", [p], [ca.densify(self._hessian), ca.densify(q), ca.densify(self._offset)], ["p"], ["P", "q", "offset"])

    def evaluate(self, x0: np.ndarray, mu: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``P`` (nw, nw), ``q`` (nw,), ``offset`` (nc,) from the symbolic definition for a
        window ``mu`` (T, n), ``Q`` (T, n, n) (slow: for checks)."""
        out = self.function(p=np.concatenate([x0, mu.ravel(), Q.ravel()]))
        return np.array(out["P"]), np.array(out["q"]).ravel(), np.array(out["offset"]).ravel()


# ---------------------------------------------------------------------------- pieces
def _predicted_states(A: np.ndarray, Bs: np.ndarray, x0: ca.SX, U: ca.SX, X: ca.SX | None) -> list[ca.SX]:
    """``x_0 .. x_N``: rolled out through eq. (46) (condensed) or the state variables."""
    if X is not None:
        return [x0] + [X[:, k] for k in range(X.size2())]
    As, Bd = ca.sparsify(ca.DM(A)), ca.sparsify(ca.DM(Bs))
    xs = [x0]
    for k in range(U.size2()):
        xs.append(ca.mtimes(As, xs[-1]) + ca.mtimes(Bd, U[:, k]))
    return xs


def _dynamics_rows(rows: _Rows, A: np.ndarray, Bs: np.ndarray, xs: list[ca.SX], U: ca.SX) -> None:
    """``x_{k+1} - A x_k - B u_k = 0`` (eq. 46) as rows of group 0 (sparse form)."""
    As, Bd = ca.sparsify(ca.DM(A)), ca.sparsify(ca.DM(Bs))
    n = A.shape[0]
    for k in range(U.size2()):
        rows.add(xs[k + 1] - ca.mtimes(As, xs[k]) - ca.mtimes(Bd, U[:, k]), np.zeros(n), np.zeros(n), 0, k, k, 0)


def _constraint_rows(rows: _Rows, constraints: list[LinearConstraint], xs: list[ca.SX], U: ca.SX, u_scale: np.ndarray,
                     blocks: list) -> tuple[list[str], list]:  # fmt: skip
    """Rows ``lower <= G x_k + H u_k <= upper`` per step; a soft group gets slacks ``s >= 0``
    (``e - s <= upper``, ``e + s >= lower``) appended to ``blocks``.

    Returns:
        the group names and the slack groups ``(name, symbols, (w1, w2))``.
    """
    N = U.size2()
    group = 1 if rows.tags else 0  # group 0 holds the dynamics when present
    names, slack_syms = [], []
    for c in constraints:
        has_up, has_lo = np.isfinite(c.upper), np.isfinite(c.lower)
        if not (has_up | has_lo).any():
            continue
        steps = range(1, N + 1) if c.H is None else range(N)
        G = None if c.G is None else ca.sparsify(ca.DM(c.G))
        Hc = None if c.H is None else ca.sparsify(ca.DM(c.H / u_scale))
        S = None
        if c.soft is not None:
            S = ca.SX.sym(f"s{group}", c.rows, len(steps))
            slack_syms.append((c.name, S, c.soft))
            blocks.append((S, len(steps)))
        iu, il, keep = np.flatnonzero(has_up).tolist(), np.flatnonzero(has_lo).tolist(), np.flatnonzero(has_up | has_lo).tolist()
        for j, k in enumerate(steps):
            e = ca.SX(0) if G is None else ca.mtimes(G, xs[k])
            if Hc is not None:
                e = e + ca.mtimes(Hc, U[:, k])
            e = ca.SX(e)
            if S is None:
                rows.add(e[keep], c.lower[keep], c.upper[keep], group, j, k, 1)
            else:
                s = S[:, j]
                lo = np.concatenate([np.full(len(iu), -np.inf), c.lower[il]])
                hi = np.concatenate([c.upper[iu], np.full(len(il), np.inf)])
                rows.add(ca.vertcat(e[iu] - s[iu], e[il] + s[il]), lo, hi, group, j, k, 1)
        names.append(c.name)
        group += 1
    return names, slack_syms


def _stage_structure(N: int, n: int, m: int, stages: list[tuple[int, int, int]]) -> dict:
    """Stage layout of the sparse form for OCP solvers (HPIPM): ``u_k -> (k, 1)``,
    ``x_k -> (k, 0)`` as sort keys of the variables, the recorded stage of each row."""
    vkey = np.concatenate([np.repeat(2 * np.arange(N) + 1, m), np.repeat(2 * np.arange(1, N + 1), n)])
    rkey = np.concatenate([np.full(size, 2 * k + kind) for k, kind, size in stages]) if stages else np.zeros(0, int)
    ng = np.zeros(N + 1, int)
    for k, kind, size in stages:
        if kind == 1:
            ng[k] += size
    return dict(N=N, nx=[0] + [n] * N, nu=[m] * N, ng=ng.tolist(), var_key=vkey, row_key=rkey, n_dyn=N * n)


def _to_scipy(M: ca.DM, rows: int, cols: int) -> sp.csc_matrix:
    spm = M.sparsity()
    colind, row = np.array(spm.colind()), np.array(spm.row())
    return sp.csc_matrix((np.array(M.nonzeros(), float), row, colind), shape=(rows, cols))


def _pattern_to_scipy(spm: ca.Sparsity) -> sp.csc_matrix:
    colind, row = np.array(spm.colind()), np.array(spm.row())
    return sp.csc_matrix((np.ones(len(row)), row, colind), shape=(spm.size1(), spm.size2()))


def _shift_index(blocks: list[tuple[int, int]]) -> np.ndarray:
    """Index map shifting each block of ``steps`` columns (``rows`` tall) by one column."""
    out = []
    start = 0
    for rows, steps in blocks:
        cols = np.minimum(np.arange(steps) + 1, steps - 1)
        out.append(start + (cols[:, None] * rows + np.arange(rows)[None]).ravel())
        start += rows * steps
    return np.concatenate(out) if out else np.zeros(0, int)


def _shift_rows(tags: list[tuple[int, int, int]]) -> np.ndarray:
    """Shift map of constraint rows tagged ``(group, step, size)`` in order."""
    starts: dict[tuple[int, int], tuple[int, int]] = {}
    pos = 0
    for g, k, size in tags:
        starts[(g, k)] = (pos, size)
        pos += size
    out = np.arange(pos)
    for (g, k), (s, size) in starts.items():
        nxt = starts.get((g, k + 1))
        if nxt is not None and nxt[1] == size:
            out[s : s + size] = np.arange(nxt[0], nxt[0] + size)
    return out
