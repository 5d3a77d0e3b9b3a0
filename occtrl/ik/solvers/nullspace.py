"""Analytic prioritised IK by nullspace projection (eq. 71-73), with damped pseudo-inverses,
hard joint limits by saturation, and continuous priorities by generalized projectors."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..._validation import check_real, finite_array
from ...qp.level_rows import LevelRows


def damped_pinv_svd(M: np.ndarray, damping: float, rank_tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """Damped pseudo-inverse ``M^T (M M^T + damping I)^-1`` (n, m) and an orthonormal basis
    (r, n) of the row space of ``M`` (m, n) (singular values above ``rank_tol``), from one SVD.

    Without damping, directions with singular values below ``rank_tol`` (relative) are
    dropped from the inverse: round-off singular values (1e-16) of an exhausted nullspace
    would otherwise be inverted and break the higher levels.

    Raises:
        InputError: ``M`` not a finite 2-D array, ``damping`` or ``rank_tol`` not finite and >= 0.
    """
    M = finite_array(M, "damped_pinv_svd: M", ndim=2)
    damping = check_real(damping, "damped_pinv_svd: damping")
    return _damped_pinv_svd(M, damping, check_real(rank_tol, "damped_pinv_svd: rank_tol"))


def _damped_pinv_svd(M: np.ndarray, damping: float, rank_tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """:func:`damped_pinv_svd` without the checks (the solvers' inner loop)."""
    U, s, Vt = np.linalg.svd(M, full_matrices=False)
    keep = s > rank_tol * max(1.0, s.max(initial=0.0))
    inv = s / (s * s + damping) if damping > 0 else np.where(keep, 1.0 / np.where(keep, s, 1.0), 0.0)
    pinv = (Vt.T * inv) @ U.T
    return pinv, Vt[keep]


def generalized_projector(rows: Sequence[np.ndarray], alphas: Sequence[float], tol: float = 1e-9) -> np.ndarray:
    """Generalized projector ``P = I - sum_i alpha_i b_i b_i^T`` (n, n).

    Liu, Tan & Padois 2016, "Generalized hierarchical control", Autonomous Robots 40(1)
    (the chapter's ref. [60]): the rows of the other tasks' Jacobians are taken in order of
    decreasing priority ``alpha`` in [0, 1] and orthonormalised (Gram-Schmidt, twice for
    accuracy); each new direction b_i keeps its task's alpha. alpha = 1 for every task gives
    the exact nullspace projector of their stacked Jacobian (strict priority), alpha = 0
    drops a task (no priority), values in between project partially: a priority that
    changes continuously changes P continuously.

    Args:
        rows: Jacobians (m_j, n) of the tasks with priority over the one being projected.
        alphas: their priorities alpha_j in [0, 1].
        tol: rows whose remainder is below ``tol`` times their norm are dependent (skipped).
    """
    n = rows[0].shape[1] if rows else 0
    P = np.eye(n)
    basis: list[np.ndarray] = []
    for j in sorted(range(len(rows)), key=lambda i: -alphas[i]):  # stable: ties keep level order
        a = float(alphas[j])
        for r in rows[j]:
            u = r.copy()
            for _ in range(2):
                for bvec in basis:
                    u -= (bvec @ u) * bvec
            nu = np.linalg.norm(u)
            if nu <= tol * max(1.0, np.linalg.norm(r)):
                continue
            u /= nu
            basis.append(u)
            if a > 0.0:
                P -= a * np.outer(u, u)
    return P


def solve_nullspace(
    levels: Sequence[LevelRows],
    lower: np.ndarray,
    upper: np.ndarray,
    damping: float,
    weight_sqrt: np.ndarray,
    priorities: np.ndarray | None = None,
    tol: float = 1e-10,
) -> tuple[np.ndarray, list[int]]:
    """Recursive nullspace projection for equality-only levels.

    Generalising eq. (73) to many levels (Siciliano & Slotine 1991), in y-space
    (dq = W^1/2 y, W the joint-space weight of Fig. 16):

        dq_k = dq_{k-1} + W^1/2 P_k (A_k W^1/2 P_k)^+_damped (b_k - A_k dq_{k-1}),

    with P_k the projector N_{k-1} onto the nullspace of all higher levels (eq. 71), or, when
    ``priorities`` is given, the generalized projector of :func:`generalized_projector` with
    alpha = ``priorities[k, j]`` for each higher level j. Joint limits are kept hard by
    saturation (Flacco, De Luca & Khatib 2012, "Prioritized multi-task motion control of
    redundant robots under hard joint constraints", IROS): a joint that would leave its bounds
    is fixed at the bound and the hierarchy is solved again without it.

    Args:
        levels: equality rows per level (no inequality rows).
        lower, upper: bounds (nv,) on dq.
        damping: lambda^2 of the damped pseudo-inverses.
        weight_sqrt: W^1/2 (nv, nv).
        priorities: optional (L, L) matrix, entry [k, j] (j < k) = priority of level j over k.
        tol: bound violation that triggers saturation.

    Returns:
        dq (nv,) and the indices of the saturated joints (tangent indices).
    """
    nv = lower.shape[0]
    free = np.ones(nv, dtype=bool)
    x_sat = np.zeros(nv)
    for _ in range(nv + 1):
        Wf = weight_sqrt * free[:, None]  # saturated joints get no motion from y
        dq = x_sat.copy()
        N = np.eye(nv)
        Js: list[np.ndarray] = []
        ids: list[int] = []
        for k, lv in enumerate(levels):
            if lv.n_eq == 0:
                continue
            Jt = lv.A @ Wf
            if priorities is None:
                P = N
            else:
                P = generalized_projector(Js, [priorities[k, j] for j in ids]) if Js else np.eye(nv)
            M = Jt @ P
            pinv, row_basis = _damped_pinv_svd(M, damping + lv.damping)
            dq += Wf @ (P @ (pinv @ (lv.b - lv.A @ dq)))
            if priorities is None:
                N = N - row_basis.T @ row_basis  # rows of M lie in range(N): exact projector update
            Js.append(Jt)
            ids.append(k)
        bad = free & ((dq < lower - tol) | (dq > upper + tol))
        if not bad.any():
            break
        x_sat[bad] = np.clip(dq[bad], lower[bad], upper[bad])
        free &= ~bad
    np.clip(dq, lower, upper, out=dq)
    return dq, np.flatnonzero(~free).tolist()
