"""Strict priorities for the IK: its levels on occtrl.qp's lexicographic hierarchy solver."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ...qp.hard_constraints import HardConstraints
from ...qp.hierarchy import HierarchyResult, HierarchyWorkspace, solve_hierarchy, solve_hierarchy_closed_form, solve_hierarchy_daqp
from ...qp.level_rows import LevelRows

#: how the strict hierarchy is solved: our exact cascade of QPs (on the IK's ``solver``,
#: first the one-QP pinned route) or DAQP's native hierarchical QP in one call
HIERARCHIES = ("cascade", "daqp")


def solve_strict(
    levels: Sequence[LevelRows],
    hard: HardConstraints,
    workspace: HierarchyWorkspace,
    damping: float,
    metric: np.ndarray,
    hierarchy: str = "cascade",
    closed_form_first: bool = False,
) -> HierarchyResult:
    """The strict (lexicographic) IK step: joint limits hard at every level, each level's
    rows minimised in least squares and then kept (:mod:`occtrl.qp.hierarchy`).

    Args:
        levels: linearised rows of each level, highest priority first.
        hard: bounds on dq (joint limits) and any hard rows.
        workspace: persistent QP solvers (kept by the IK).
        damping, metric: Tikhonov weight on ``||dq||^2_M`` at every level.
        hierarchy: ``"cascade"`` (exact) or ``"daqp"`` (DAQP's native hierarchical QP).
        closed_form_first: try the nested-nullspace closed form first (exact when no bound
            or inequality is active).
    """
    if hierarchy == "daqp":
        return solve_hierarchy_daqp(levels, hard)
    if closed_form_first:
        res = solve_hierarchy_closed_form(levels, hard, damping, metric)
        if res is not None:
            return res
    return solve_hierarchy(levels, hard, workspace, damping, metric)
