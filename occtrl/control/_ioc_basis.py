"""Parametrizations of the IOC weights (:mod:`occtrl.control.ioc`): matrix bases and the PSD projection."""

from __future__ import annotations

import numpy as np

from ..exceptions import InputError


def sym_basis(n: int, form: str) -> np.ndarray:
    """Basis of diagonal (n, n, n) or symmetric (n(n+1)/2, n, n) matrices."""
    if form == "diag":
        return np.stack([np.outer(e, e) for e in np.eye(n)])
    if form == "full":
        out = []
        for a in range(n):
            for b in range(a, n):
                E = np.zeros((n, n))
                E[a, b] = E[b, a] = 1.0
                out.append(E)
        return np.stack(out)
    if form == "scalar":
        return np.eye(n)[None]
    raise InputError(f"form must be 'scalar', 'diag' or 'full', got {form!r}")


def diag_mask(n: int, form: str) -> np.ndarray:
    """Which basis parameters are diagonal entries (bounded below by 0)."""
    if form in ("diag", "scalar"):
        return np.ones(1 if form == "scalar" else n, bool)
    return np.array([a == b for a in range(n) for b in range(a, n)])


def psd_projection(M: np.ndarray, floor: float = 0.0) -> tuple[np.ndarray, bool]:
    """Nearest symmetric matrix with eigenvalues >= ``floor`` (Frobenius norm) and whether
    an eigenvalue had to be clipped."""
    w, V = np.linalg.eigh(0.5 * (M + M.T))
    clipped = bool(w.min() < floor)
    return (V * np.maximum(w, floor)) @ V.T, clipped
