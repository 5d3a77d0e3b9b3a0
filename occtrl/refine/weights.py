"""Cost-to-weight maps of reward-weighted optimization (chapter eq. 64), the functional core.

Every function takes costs (lower is better), shape (N,) or (N, T), and returns weights
that are non-negative and sum to one along the sample axis. Non-finite costs get weight 0.
"""

from __future__ import annotations

import numpy as np

from .._validation import as_array, check_count, check_real, finite_array
from ..exceptions import InputError


def _costs(costs: object) -> np.ndarray:
    """Costs (N,) or (N, T) as a float copy, at least one sample."""
    c = as_array(costs, "costs")
    if c.ndim not in (1, 2) or c.shape[0] == 0:
        raise InputError(f"costs: expected shape (N,) or (N, T) with N >= 1 samples, got {c.shape}")
    return c


def _finite(costs: np.ndarray) -> np.ndarray:
    ok = np.isfinite(costs)
    if not ok.any(axis=0).all():
        raise InputError("every sample's cost is non-finite: no update is possible")
    return ok


def cem_weights(costs: np.ndarray, n_elite: int) -> np.ndarray:
    """CEM: ``w_n = 1/N_e`` for the ``N_e`` lowest costs, 0 otherwise (per column for (N, T)).

    Ties are broken by sample order. When fewer than ``N_e`` costs are finite, the finite
    ones share the weight.

    Raises:
        InputError: ``n_elite`` not an integer in ``[1, N]``, or no finite cost.
    """
    costs = _costs(costs)
    N = costs.shape[0]
    n_elite = check_count(n_elite, "n_elite (elites among the samples)", 1, N)
    ok = _finite(costs)
    order = np.argsort(np.where(ok, costs, np.inf), axis=0, kind="stable")
    rank = np.empty_like(order)
    np.put_along_axis(rank, order, np.arange(N).reshape((N,) + (1,) * (costs.ndim - 1)), axis=0)
    n_e = np.minimum(n_elite, ok.sum(axis=0))
    return np.where(rank < n_e, 1.0 / n_e, 0.0)


def pibb_weights(costs: np.ndarray, eliteness: float = 10.0) -> np.ndarray:
    """PI^BB: ``w_n ∝ exp(-h (c_n - min c) / (max c - min c))`` (per column for (N, T) costs).

    Equal costs give equal weights.
    """
    costs = _costs(costs)
    eliteness = check_real(eliteness, "eliteness")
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
    """PI^2's averaging over time steps (eq. 65): ``w_t = (T - t) / sum_{s=1}^{T} (T - s)``
    for ``t = 1..T``, returned as ``w[t - 1]``, shape (T,).

    Earlier steps weigh more; the last step gets weight 0 (its update influences no later
    step). For ``T = 1`` the sum is 0: the single step gets weight 1 (PI^2 is then PI^BB).
    """
    T = check_count(T, "T (time steps)", 1)
    if T == 1:
        return np.ones(1)
    return np.arange(T - 1, -1, -1, dtype=float) / (0.5 * T * (T - 1))


def cost_to_go(step_costs: np.ndarray) -> np.ndarray:
    """``S_{n,t} = sum_{s >= t} c_{n,s}`` for finite step costs of shape (N, T).

    Raises:
        InputError: not (N, T) with N, T >= 1, or a non-finite step cost (the sample and
            step are named; :meth:`Optimizer.tell` drops such rollouts before the update).
    """
    c = finite_array(step_costs, "step_costs", ndim=2)
    if c.shape[0] == 0 or c.shape[1] == 0:
        raise InputError(f"step_costs: expected shape (N, T) with N, T >= 1, got {c.shape}")
    return np.cumsum(c[:, ::-1], axis=1)[:, ::-1]
