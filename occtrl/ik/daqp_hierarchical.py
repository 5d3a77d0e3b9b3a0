"""Strict hierarchy in one call: DAQP's native hierarchical (lexicographic) QP."""

from __future__ import annotations

from collections.abc import Sequence

import daqp
import numpy as np

from .level_rows import LevelRows

_BIG = 1e30


class DaqpHierarchical:
    """DAQP 0.11 hierarchical least-distance QP (Arnstrom, Bemporad & Axehill, DAQP).

    Each level's rows are soft constraints ``bl <= M dq <= bu`` (equalities bl = bu); DAQP
    minimises their violation level by level (slack weight 1/rho_soft = 1e8 against
    ``||dq||^2``, i.e. an implicit damping of 1e-8 that the caller cannot change) and then
    freezes it. The joint bounds are the simple bounds of level 0: feasible from any
    configuration within the limits, hence hard at every level.

    Measured (tests/test_daqp_hierarchical.py, tests/test_ik.py): agrees with the exact
    lexicographic answer to 1e-5 on random feasible hierarchies and with the cascade to 1e-3
    on a Talos step; on an infeasible level DAQP freezes approximate slacks (a level-1
    residual 1 % above the optimum on a random 10-variable problem), so the cascade
    (``backend="daqp" | "proxsuite" | "osqp"``) is the exact route. No warm start: the
    Python ``daqp.Model`` cannot be set up without a Hessian.
    """

    name = "daqp_hqp"

    def __init__(self) -> None:
        self.iterations = 0
        self.ok = True

    def solve(self, levels: Sequence[LevelRows], lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
        nv = lower.shape[0]
        M = np.vstack([np.vstack([lv.A, lv.G]) for lv in levels])
        bu = np.concatenate([np.minimum(upper, _BIG)] + [np.r_[lv.b, lv.h] for lv in levels])
        bl = np.concatenate([np.maximum(lower, -_BIG)] + [np.r_[lv.b, np.full(lv.n_in, -_BIG)] for lv in levels])
        sizes = [lv.n_eq + lv.n_in for lv in levels]
        bp = (nv + np.cumsum(sizes)).astype(np.int32)
        sense = np.zeros(bu.shape[0], dtype=np.int32)
        x, _, flag, info = daqp.solve(None, None, M, bu, bl, sense, break_points=bp)
        self.iterations = int(info["iterations"])
        self.ok = flag >= 1 and bool(np.all(np.isfinite(x)))
        return np.array(x) if self.ok else np.zeros(nv)
