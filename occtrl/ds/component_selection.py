"""Number of Gaussians of a DS's GMM by the BIC curve's elbow, as ds-opt selects K for SEDS.

ds-opt (Figueroa & Billard; ``discover_local_models`` with ``est_options.type = 1``, the
protocol of the published MATLAB SEDS statistics on LASA) fits a full-covariance GMM on the
joint ``[x, xdot]`` training data for K = 1..15 (best of 10 k-means++ starts, regularization
1e-6), computes the BIC of each, and takes the elbow of that curve rather than its minimum
(``fit_gmm_bic`` + ``ml_curve_opt``): the larger of the point farthest from the chord
joining the curve's ends ("line") and the highest peak of its second difference
("derivatives"). On LASA this gives K = 4-6 where the BIC minimum is at 15 or beyond.
"""

from __future__ import annotations

import warnings

import numpy as np

from .._validation import finite_array
from ..exceptions import ConvergenceWarning, InputError
from ..models import GMM


def bic_curve(X: np.ndarray, k_max: int = 15, n_init: int = 5, reg: float = 1e-6, max_iter: int = 100,
              random_state: int | None = 0) -> np.ndarray:
    """BIC of full-covariance GMMs with K = 1..k_max components, the best of ``n_init``
    k-means++ starts each.

    Args:
        X: data, shape (N, D) (for a DS: ``[x, xdot]``, in data units).
        k_max: largest K.
        n_init: EM starts per K (ds-opt: 10).
        reg: added to the covariances' diagonals, squared data units.
        max_iter: EM iterations per start.
        random_state: seed of the first start (start r uses ``random_state + r``).

    Returns:
        BIC values, shape (k_max,) (index K - 1).
    """
    X = finite_array(X, "X", ndim=2)
    if int(k_max) != k_max or not 1 <= k_max <= X.shape[0]:
        raise InputError(f"k_max must be an integer in [1, {X.shape[0]}] (the samples), got {k_max}")
    seed = 0 if random_state is None else int(random_state)
    out = np.empty(int(k_max))
    with warnings.catch_warnings():  # the best of several starts is kept: one unconverged start is no news
        warnings.simplefilter("ignore", ConvergenceWarning)
        for k in range(1, int(k_max) + 1):
            fits = (GMM(k, "full", reg=reg, init="kmeans++", max_iter=max_iter, tol=1e-6, random_state=seed + r).fit(X)
                    for r in range(max(1, int(n_init))))
            out[k - 1] = min(g.bic(X) for g in fits)
    return out


def elbow(curve: np.ndarray) -> int:
    """ds-opt's elbow of a decreasing curve (``ml_curve_opt`` and ``fit_gmm_bic``), as the
    1-based index K: the larger of the "line" and the first "derivatives" choice."""
    c = finite_array(curve, "curve", ndim=1)
    n = c.size
    if n < 3:
        return int(np.argmin(c)) + 1
    pts = np.column_stack([np.arange(1, n + 1), c])
    u = (pts[-1] - pts[0]) / np.linalg.norm(pts[-1] - pts[0])
    rel = pts - pts[0]
    dist = np.linalg.norm(rel - np.outer(rel @ u, u), axis=1)
    k_line = int(np.argmax(dist)) + 1
    d1 = np.r_[0.0, np.diff(c)]
    d2 = np.r_[0.0, np.diff(d1)]
    peaks = np.flatnonzero((d2[1:-1] > d2[:-2]) & (d2[1:-1] > d2[2:])) + 1
    if peaks.size == 0:
        return k_line
    k_der = int(peaks[np.argmax(d2[peaks])]) + 1
    return k_der if k_line < k_der else k_line


def select_n_components(X: np.ndarray, k_max: int = 15, n_init: int = 5, reg: float = 1e-6,
                        random_state: int | None = 0) -> tuple[int, np.ndarray]:
    """``(K, bic)``: the elbow of :func:`bic_curve` (ds-opt's model selection for SEDS)."""
    bic = bic_curve(X, k_max, n_init, reg, random_state=random_state)
    return elbow(bic), bic
