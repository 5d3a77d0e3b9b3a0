"""Cost-to-weight maps of reward-weighted optimization (chapter eq. 64), the functional core.

Every function takes costs (lower is better), shape (N,) or (N, T), and returns weights
that are non-negative and sum to one along the sample axis. Non-finite costs get weight 0.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import InputError


def _finite(costs: np.ndarray) -> np.ndarray:
    ok = np.isfinite(costs)
    if not ok.any(axis=0).all():
        raise InputError("every sample's cost is non-finite: no update is possible")
    return ok


def cem_weights(costs: np.ndarray, n_elite: int) -> np.ndarray:
    """CEM: ``w_n = 1/N_e`` for the ``N_e`` lowest costs, 0 otherwise."""
    costs = np.asarray(costs, dtype=float)
    ok = _finite(costs)
    order = np.argsort(np.where(ok, costs, np.inf), kind="stable")
    n_elite = int(min(max(1, n_elite), ok.sum()))
    w = np.zeros_like(costs)
    w[order[:n_elite]] = 1.0 / n_elite
    return w


def pibb_weights(costs: np.ndarray, eliteness: float = 10.0) -> np.ndarray:
    """PI^BB: ``w_n ∝ exp(-h (c_n - min c) / (max c - min c))`` (per column for (N, T) costs).

    Equal costs give equal weights.
    """
    costs = np.asarray(costs, dtype=float)
    ok = _finite(costs)
    c = np.where(ok, costs, np.nan)
    lo = np.nanmin(c, axis=0)
    rng = np.nanmax(c, axis=0) - lo
    rng = np.where(rng > 0, rng, 1.0)
    w = np.where(ok, np.exp(-eliteness * (np.where(ok, costs, 0.0) - lo) / rng), 0.0)
    return w / w.sum(axis=0)


def power_weights(costs: np.ndarray, eliteness: float = 10.0) -> np.ndarray:
    """PoWER: reward-weighted, ``w_n = r_n / sum_m r_m`` with the return ``r_n`` an
    exponential transform of the cost (positive, as PoWER needs), ``r_n = exp(-h c~_n)``.

    Identical to :func:`pibb_weights` as a map; PoWER differs in *which* samples it weighs
    (the best rollouts so far, with importance re-use).
    """
    return pibb_weights(costs, eliteness)


def time_weights(T: int) -> np.ndarray:
    """PI^2's averaging over time steps: ``w_t = (T - t) / sum_s (T - s)`` (eq. 65), t = 0..T-1."""
    w = np.arange(T, 0, -1, dtype=float)
    return w / w.sum()


def cost_to_go(step_costs: np.ndarray) -> np.ndarray:
    """``S_{n,t} = sum_{s >= t} c_{n,s}`` for step costs of shape (N, T)."""
    return np.cumsum(np.asarray(step_costs, dtype=float)[:, ::-1], axis=1)[:, ::-1]
