"""Recognition of a task hierarchy from demonstrated joint motion (chapter section 4.4).

The nullspace-residual method of Hak et al. (the chapter's ref. [29], "Reverse control for
humanoid robot task recognition", IEEE T-SMC-B 42(6), 2012): the candidate tasks and their
controllers are known, the hierarchy that produced the motion is not. At every step t the
demonstration gives the joint displacement ``dq_t`` and each candidate k its linearised rows
``A_k dq = b_k`` (Jacobian and commanded task displacement, as :meth:`occtrl.ik.Task.rows`).

If the motion was produced by the recursive nullspace solution (eq. 71-73 generalised to
many levels, :func:`occtrl.ik.solve_nullspace`),

    dq = sum_j N_{j-1} M_j^# (b_j - A_j dq_{j-1}),    M_j = A_j N_{j-1},

then, once the levels above j are known (explained motion ``dq_{j-1}``, projector
``N_{j-1}``, residual ``r = N_{j-1} dq``), the component of the residual in the row space of
``M_j`` is *exactly* ``M_j^# (b_j - A_j dq_{j-1})``: the lower levels live in the nullspace of
``M_j``. The mismatch

    m_k = || Pi_row(M_k) r - M_k^# (b_k - A_k dq_{j-1}) ||

is therefore zero for the true next task, conflicts with higher levels included, and not for
a task further down that conflicts with it, nor for a task that is not in the hierarchy. The
best candidate is selected, its effect cancelled by projecting the residual into its
nullspace, and the search repeats until the residual is null.

Tasks that never conflict cannot be ordered from motion alone: a task whose commanded
velocity is fully achieved scores zero at every level above its own, and both orders of two
compatible tasks produce the same motion. The report lists, per level, the candidates tied with
the selected one (mismatch within ``tie_tol``), and :meth:`PriorityRecognition.consistent_with`
checks a hierarchy against the recognised order up to these ties. On a humanoid most pairs of
3-D tasks are compatible (30-odd joints): only conflicting tasks (a full-rank posture at the
bottom, targets that cannot all be met) are ordered by the motion.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .._validation import as_array, check_finite
from ..exceptions import InputError
from ..ik.robot_state import RobotState
from ..ik.solvers.nullspace import _damped_pinv_svd
from ..ik.tasks.task import Task
from ..robots.robot import Robot


@dataclass
class PriorityRecognition:
    """Result of :func:`recognize_priorities`.

    Attributes:
        order: indices of the recognised tasks, highest priority first.
        names: their names.
        mismatch: per recognised level, the mismatch energy ``sum_t m_k,t^2 / sum_t ||dq_t||^2``
            of the selected task (0 for an exact demonstration).
        runner_up: per level, the mismatch of the second-best admissible candidate (inf if none).
        residual: fraction of the motion energy left unexplained after each level,
            ``sum_t ||r_t||^2 / sum_t ||dq_t||^2``; ``residual[0]`` is before any level (1).
        scores: per level, the mismatch of every candidate (nan: already selected or
            explaining less than ``min_explained``), shape (levels, K).
        tied: per level, the other candidates whose mismatch is within ``tie_tol`` of the
            selected one's: the motion does not tell them apart at that level.
        rejected: candidates not in the recognised hierarchy.
        stopped: why the search ended: ``"residual"`` (null residual), ``"mismatch"`` (no
            candidate explains the residual) or ``"candidates"`` (none left).
    """

    order: list[int]
    names: list[str]
    mismatch: list[float]
    runner_up: list[float]
    residual: list[float]
    scores: np.ndarray
    tied: list[list[int]] = field(default_factory=list)
    rejected: list[int] = field(default_factory=list)
    stopped: str = ""

    def consistent_with(self, hierarchy: Sequence[int]) -> bool:
        """Whether ``hierarchy`` (candidate indices, highest first) has the recognised tasks
        and, up to the reported ties, their order: every pair the two orders rank differently
        was tied at the level where the recognition picked the first of the pair."""
        if sorted(hierarchy) != sorted(self.order):
            return False
        rank = {k: i for i, k in enumerate(hierarchy)}
        for i, a in enumerate(self.order):
            for bb in self.order[i + 1 :]:
                if rank[bb] < rank[a] and bb not in self.tied[i]:
                    return False
        return True


def _check_rows(dq: np.ndarray, A: Sequence[np.ndarray], b: Sequence[np.ndarray]) -> tuple[np.ndarray, list, list]:
    dq = as_array(dq, "dq")
    if dq.ndim != 2:
        raise InputError(f"dq: expected (T, nv) joint displacements, got shape {dq.shape}")
    check_finite(dq, "dq")
    T, nv = dq.shape
    if len(A) != len(b) or not A:
        raise InputError(f"need as many Jacobian stacks as right-hand sides (one per candidate), got {len(A)} and {len(b)}")
    As, bs = [], []
    for k, (Ak, bk) in enumerate(zip(A, b)):
        Ak, bk = as_array(Ak, f"A[{k}]"), as_array(bk, f"b[{k}]")
        if Ak.ndim != 3 or Ak.shape[0] != T or Ak.shape[2] != nv:
            raise InputError(f"candidate {k}: A must have shape ({T}, m_{k}, {nv}), got {Ak.shape}")
        if bk.shape != Ak.shape[:2]:
            raise InputError(f"candidate {k}: b must have shape {Ak.shape[:2]}, got {bk.shape}")
        check_finite(Ak, f"A[{k}]")
        check_finite(bk, f"b[{k}]")
        As.append(Ak)
        bs.append(bk)
    return dq, As, bs


def recognize_priorities(
    dq: np.ndarray,
    A: Sequence[np.ndarray],
    b: Sequence[np.ndarray],
    names: Sequence[str] | None = None,
    damping: float = 0.0,
    residual_tol: float = 1e-3,
    mismatch_tol: float = 0.05,
    min_explained: float = 1e-4,
    known: Sequence[int] = (),
    tie_tol: float = 1e-9,
) -> PriorityRecognition:
    """Recover the priority order of candidate tasks from joint motion (nullspace residuals).

    Args:
        dq: demonstrated joint displacements (T, nv) (``v_t dt``, tangent space).
        A: per candidate k, its Jacobian rows along the demonstration (T, m_k, nv).
        b: per candidate k, its commanded task displacement (T, m_k) (``-gain e_k``).
        names: candidate names (default ``"task k"``).
        damping: lambda^2 of the damped pseudo-inverses, the same as the demonstrator's
            (:class:`occtrl.ik.IK` ``damping``), in [task]^2 / [joint]^2; 0 for exact ones.
        residual_tol: stop when the unexplained fraction of the motion energy is below this.
        mismatch_tol: a candidate is accepted at a level only if its mismatch energy
            (fraction of the motion energy, see :class:`PriorityRecognition`) is below this.
        min_explained: a candidate must explain at least this fraction of the motion energy
            at its level (a task that asks for nothing and gets nothing explains no motion:
            it says nothing about the hierarchy).
        known: candidates known to be at the top, in this order (e.g. the feet contacts):
            they are cancelled first without being scored.
        tie_tol: candidates whose mismatch energy is within this of the best one's are
            reported as tied (set it to the noise floor of the measured motion, about
            ``noise_fraction^2 * m / nv`` for a relative joint-velocity noise).

    Returns:
        :class:`PriorityRecognition`.

    Raises:
        InputError: inconsistent shapes, non-finite data, or a motion with no energy.
    """
    dq, As, bs = _check_rows(dq, A, b)
    T, nv = dq.shape
    K = len(As)
    names = [f"task {k}" for k in range(K)] if names is None else list(names)
    if len(names) != K:
        raise InputError(f"names: expected {K} names, got {len(names)}")
    if any(not 0 <= k < K for k in known) or len(set(known)) != len(known):
        raise InputError(f"known: distinct candidate indices in [0, {K}) expected, got {list(known)}")
    energy = float(np.sum(dq * dq))
    if not energy > 0:
        raise InputError("dq: the demonstration has no motion (all joint displacements are zero)")
    N = np.broadcast_to(np.eye(nv), (T, nv, nv)).copy()  # projector of the selected levels, per step
    explained = np.zeros_like(dq)  # dq_{j-1}: motion of the selected levels
    for k in known:
        _, pred, bases = _level(dq, As[k], bs[k], N, explained, damping)
        _cancel(N, explained, pred, bases)
    return _search(dq, As, bs, N, explained, names, known, energy, damping,
                   residual_tol=residual_tol, mismatch_tol=mismatch_tol, min_explained=min_explained, tie_tol=tie_tol)  # fmt: skip


def _level(
    dq: np.ndarray, A_k: np.ndarray, b_k: np.ndarray, N: np.ndarray, explained: np.ndarray, damping: float
) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """Row-space component of the residual (T, nv), its prediction by the candidate of rows
    ``A_k`` (T, m, nv), ``b_k`` (T, m) below the selected levels (projector ``N`` (T, nv, nv),
    explained motion (T, nv)), and the orthonormal row bases of ``A_k N`` per step."""
    proj = np.empty_like(dq)
    pred = np.empty_like(dq)
    bases = []
    for t in range(dq.shape[0]):  # one SVD per step: sequential in the level, tight
        M = A_k[t] @ N[t]
        pinv, basis = _damped_pinv_svd(M, damping)
        if damping == 0.0:  # undamped: drop the numerically-zero singular directions
            pinv = basis.T @ (basis @ pinv)
        r = dq[t] - explained[t]
        proj[t] = basis.T @ (basis @ r)
        pred[t] = N[t] @ (pinv @ (b_k[t] - A_k[t] @ explained[t]))
        bases.append(basis)
    return proj, pred, bases


def _cancel(N: np.ndarray, explained: np.ndarray, pred: np.ndarray, bases: list[np.ndarray]) -> None:
    """Add a selected level to ``explained`` and ``N`` (both updated in place)."""
    # the demonstrator's own update: dq_j = dq_{j-1} + N M^# (...), N_j = N_{j-1} - B^T B
    explained[:] += pred
    for t in range(N.shape[0]):
        N[t] -= bases[t].T @ bases[t]


def _scores(
    dq: np.ndarray, As: list[np.ndarray], bs: list[np.ndarray], N: np.ndarray, explained: np.ndarray,
    remaining: list[int], energy: float, damping: float, min_explained: float,
) -> tuple[np.ndarray, dict[int, tuple[np.ndarray, list[np.ndarray]]]]:  # fmt: skip
    """Mismatch energy of every remaining candidate at the next level (K,) (nan: not scored)
    and, for the admissible ones, their predicted motion and row bases."""
    scores = np.full(len(As), np.nan)
    cache = {}
    for k in remaining:
        proj, pred, bases = _level(dq, As[k], bs[k], N, explained, damping)
        if float(np.sum(proj * proj)) / energy < min_explained:
            continue
        d = proj - pred
        scores[k] = float(np.sum(d * d)) / energy
        cache[k] = (pred, bases)
    return scores, cache


def _search(
    dq: np.ndarray, As: list[np.ndarray], bs: list[np.ndarray], N: np.ndarray, explained: np.ndarray,
    names: list[str], known: Sequence[int], energy: float, damping: float, *, residual_tol: float,
    mismatch_tol: float, min_explained: float, tie_tol: float,
) -> PriorityRecognition:  # fmt: skip
    """Select the best candidate level by level below the ``known`` ones (already cancelled
    in ``N`` and ``explained``) until the residual is null or no candidate explains it."""
    K = len(As)
    remaining = [k for k in range(K) if k not in known]
    res = dq - explained
    residual = [float(np.sum(res * res)) / energy]
    order, mism, runner, score_rows, tied = [], [], [], [], []
    stopped = "candidates"
    while remaining:
        if residual[-1] <= residual_tol:
            stopped = "residual"
            break
        scores, cache = _scores(dq, As, bs, N, explained, remaining, energy, damping, min_explained)
        score_rows.append(scores)
        if not cache:
            stopped = "mismatch"
            break
        ranked = sorted(cache, key=lambda k: scores[k])
        best = ranked[0]
        if scores[best] > mismatch_tol:
            stopped = "mismatch"
            break
        _cancel(N, explained, *cache[best])
        order.append(best)
        mism.append(float(scores[best]))
        runner.append(float(scores[ranked[1]]) if len(ranked) > 1 else np.inf)
        tied.append([k for k in ranked[1:] if scores[k] <= scores[best] + tie_tol])
        remaining.remove(best)
        res = dq - explained
        residual.append(float(np.sum(res * res)) / energy)
    else:
        if residual[-1] <= residual_tol:
            stopped = "residual"
    return PriorityRecognition(
        order=order,
        names=[names[k] for k in order],
        mismatch=mism,
        runner_up=runner,
        residual=residual,
        scores=np.array(score_rows).reshape(-1, K),
        tied=tied,
        rejected=[k for k in range(K) if k not in order and k not in known],
        stopped=stopped,
    )


def task_rows_along(
    robot: Robot, tasks: Sequence[Task], qs: np.ndarray, targets: Sequence[Sequence | None] | None = None
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Linearised rows of IK tasks along a recorded motion, for :func:`recognize_priorities`.

    Args:
        robot: the :class:`~occtrl.robots.Robot`.
        tasks: candidate :class:`~occtrl.ik.Task` objects (their gains and weights are the
            candidate controllers).
        qs: configurations (T, nq) at which each step was taken.
        targets: per task, its target along the motion (T, ...) passed to ``set_target`` at
            every step, or None for a fixed target / a task holding its first pose.

    Returns:
        ``(A, b)``: lists with per task (T, m_k, nv) and (T, m_k).
    """
    qs = as_array(qs, "qs", ndim=2)
    check_finite(qs, "qs")
    T = qs.shape[0]
    targets = [None] * len(tasks) if targets is None else list(targets)
    if len(targets) != len(tasks):
        raise InputError(f"targets: expected one entry per task ({len(tasks)}), got {len(targets)}")
    for k, tg in enumerate(targets):
        if tg is not None and len(tg) != T:
            raise InputError(f"targets[{k}]: expected {T} targets (one per step), got {len(tg)}")
    state = RobotState(robot)
    A = [np.empty((T, t.dim, robot.nv)) for t in tasks]
    b = [np.empty((T, t.dim)) for t in tasks]
    for t in range(T):
        state.update(qs[t])
        for k, task in enumerate(tasks):
            if targets[k] is not None:
                task.set_target(targets[k][t])
            A[k][t], b[k][t] = task.rows(state)
    return A, b
