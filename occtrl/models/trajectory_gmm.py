"""Trajectory-GMM: a mixture on static and dynamic features (chapter section 3.6.2, eq. 32-36).

Positions ``x_t`` (D) are augmented with C - 1 finite-difference derivatives into
``zeta_t = [x_t, dx_t, ..., d^{C-1}x_t]`` (DC, eq. 32). Over a horizon T, ``zeta = Phi x``
with a sparse operator ``Phi`` (DCT x DT, eq. 33) built as ``kron(Phi_1D, I_D)``. Given a
state sequence ``s`` (from an HSMM, a GMM, or a demonstration), the trajectory maximizing
``N(Phi x | mu_s, Sigma_s)`` is the weighted least-squares solution (eq. 35-36)::

    x_hat = (Phi^T Sigma_s^-1 Phi)^-1 Phi^T Sigma_s^-1 mu_s,   Sigma_x = sigma (Phi^T Sigma_s^-1 Phi)^-1.

``Phi^T Sigma_s^-1 Phi`` is banded (half-bandwidth ``D C - 1``) and is factored with a
banded Cholesky, so the cost is linear in T.

Layout: ``zeta_t`` is derivative-major (``[x_t (D), dx_t (D), ...]``), matching
:meth:`occtrl.data.Demos.features` and ``Integrator`` states ``[x, dx, ...]``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from math import comb
from typing import Any

import numpy as np
import scipy.linalg
import scipy.sparse as sp

from .._validation import as_array, check_count, check_real, check_states
from ..exceptions import InputError
from ..reference import DEFAULT_REG, Reference
from .base import Model
from .gmm import GMM
from .sequences import as_sequences

BORDERS = ("shift", "zero")


def _check_C(C: int) -> int:
    return check_count(C, "C", maximum=10)  # the number of derivatives, the position included


def difference_operator(T: int, C: int, dt: float, border: str = "shift") -> sp.csr_matrix:
    """The one-dimensional operator ``Phi_1D`` (CT x T): rows ``t C + c`` give ``d^c x_t``.

    Derivative c at step t is the backward difference
    ``dt^-c sum_i (-1)^i binom(c, i) x_{t-i}`` (eq. 32 for C = 3).

    Args:
        T: number of steps (>= C).
        C: number of derivatives including the position (C = 1: ``Phi = I``).
        dt: time step in seconds (> 0).
        border: for the first steps, where the backward stencil would reach before the start:
            ``"shift"`` uses the first complete stencil (one-sided differences: the
            derivative at step t < c equals the one at step c); ``"zero"`` truncates it, as
            if the trajectory were zero before the start (the choice of pbdlib's code).

    Returns:
        sparse matrix of shape (C T, T).
    """
    C = _check_C(C)
    T = check_count(T, "difference_operator: T")
    if T < C:
        raise InputError(f"difference_operator: T={T} steps is fewer than C={C}")
    dt = check_real(dt, "dt", strict=True, unit="s")
    with np.errstate(all="ignore"):
        top = np.float64(dt) ** (C - 1)  # the highest derivative divides by it
        inverse = np.float64(1.0) / top
    if not (np.isfinite(top) and np.isfinite(inverse)):
        raise InputError(f"dt={dt:g} s: dt^{C - 1} of the order-{C - 1} differences leaves the float64 range")
    if border not in BORDERS:
        raise InputError(f"border must be one of {BORDERS}, got {border!r}")
    rows, cols, vals = [], [], []
    t = np.arange(T)
    for c in range(C):
        coef = np.array([(-1) ** i * comb(c, i) for i in range(c + 1)]) / dt**c  # on x_{t-i}
        end = np.maximum(t, c) if border == "shift" else t  # the stencil's last sample
        for i in range(c + 1):
            col = end - i
            keep = col >= 0  # only "zero" drops samples before the start
            rows.append(t[keep] * C + c)
            cols.append(col[keep])
            vals.append(np.full(keep.sum(), coef[i]))
    return sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(C * T, T)
    )


def dynamic_operator(T: int, D: int, C: int, dt: float, border: str = "shift") -> sp.csr_matrix:
    """The operator ``Phi = kron(Phi_1D, I_D)`` of eq. 33, sparse, shape (D C T, D T).

    ``zeta = Phi x`` with ``x = [x_1; ...; x_T]`` (DT) and ``zeta = [zeta_1; ...; zeta_T]``,
    ``zeta_t = [x_t; dx_t; ...]``. See :func:`difference_operator` for ``border``.
    """
    return sp.kron(difference_operator(T, C, dt, border), sp.identity(int(D)), format="csr")


def dynamic_features(x: Any, C: int, dt: float, border: str = "shift") -> np.ndarray | list[np.ndarray]:
    """``zeta_t = [x_t, dx_t, ..., d^{C-1} x_t]`` of one trajectory (T, D) -> (T, D C), or of a
    list of trajectories (a list back). Uses the same operator as the retrieval, so a model
    trained on these features is consistent with :func:`trajectory_from_states`."""
    single = not isinstance(x, (list, tuple)) and not hasattr(x, "features")
    C = _check_C(C)
    seqs = as_sequences(x, name="x", min_length=C)
    out = []
    for s in seqs:
        T, D = s.shape
        c = s.mean(axis=0)  # differences of (x - c): data far from the origin keep their digits
        f = (dynamic_operator(T, D, C, dt, border) @ (s - c).reshape(-1)).reshape(T, D * C)
        out.append(f + _constant_features(c, T, C, dt, border).reshape(T, D * C))
    return out[0] if single else out


def _constant_features(c: np.ndarray, T: int, C: int, dt: float, border: str) -> np.ndarray:
    """``Phi`` applied to the constant trajectory ``x_t = c``, flat (D C T,): exactly ``c`` on
    the positions and 0 on the derivatives with the "shift" border (its stencils annihilate
    constants); the truncated "zero" stencils do not."""
    if border == "shift":
        f = np.zeros((T, C, c.size))
        f[:, 0] = c
        return f.reshape(-1)
    return dynamic_operator(T, c.size, C, dt, border) @ np.tile(c, T)


def _state_blocks(
    means: np.ndarray, covariances: np.ndarray, states: np.ndarray, reg: float
) -> tuple[np.ndarray, np.ndarray]:
    """Per-step targets (T, DC) and precisions (T, DC, DC) of a state sequence."""
    K, DC = means.shape
    if covariances.shape != (K, DC, DC):
        raise InputError(f"covariances: expected shape {(K, DC, DC)}, got {covariances.shape}")
    S = 0.5 * (covariances + np.swapaxes(covariances, 1, 2)) + reg * np.eye(DC)
    try:
        L = np.linalg.cholesky(S)
    except np.linalg.LinAlgError:
        bad = int(np.argmin(np.linalg.eigvalsh(S).min(axis=1)))
        raise InputError(f"covariance of state {bad} is not positive definite (increase reg)") from None
    Linv = np.linalg.inv(L)
    prec = np.swapaxes(Linv, 1, 2) @ Linv
    return means[states], prec[states]


def trajectory_from_states(
    means: Any,
    covariances: Any,
    states: Any,
    dt: float,
    C: int,
    border: str = "shift",
    scale: float = 1.0,
    reg: float = 0.0,
    full_covariance: bool = False,
) -> tuple[np.ndarray, np.ndarray] | tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Trajectory distribution from a state sequence (eq. 34-36).

    Args:
        means: state means on ``[x, dx, ...]``, shape (K, D C).
        covariances: full state covariances, shape (K, D C, D C).
        states: state index at each step, shape (T,) (T >= C).
        dt: time step (s) of the derivatives the model was trained on.
        C: number of derivatives in the states (C = 1: positions only, ``Phi = I``).
        border: border handling of ``Phi`` (see :func:`difference_operator`); use the one
            the training features were computed with (:func:`dynamic_features`).
        scale: the factor sigma of eq. 36 on the covariance.
        reg: added to the state covariances' diagonals before inversion (squared units).
        full_covariance: also return the full (D T, D T) covariance.

    Returns:
        ``(x_hat (T, D), cov (T, D, D))``: the mean trajectory and its per-step covariance
        blocks (the diagonal blocks of ``Sigma_x``) [, ``Sigma_x`` (D T, D T)].
    """
    means = as_array(means, "means", ndim=2)
    covariances = as_array(covariances, "covariances", ndim=3)
    C = _check_C(C)
    scale = check_real(scale, "scale (sigma of eq. 36)", strict=True)
    K, DC = means.shape
    if DC % C:
        raise InputError(f"means have {DC} columns, not a multiple of C={C}")
    D = DC // C
    s = check_states(states, K)
    T = s.size
    mu_s, W = _state_blocks(means, covariances, s, reg)
    Phi = dynamic_operator(T, D, C, dt, border)
    Wbd = sp.block_diag(list(W), format="csr")  # Sigma_s^-1, block diagonal
    PtW = Phi.T @ Wbd
    H = (PtW @ Phi).tocsr()  # Phi^T Sigma_s^-1 Phi: banded
    # solve for x - c, c the mean position target: far from the origin (data at 1e9) the
    # ill-conditioned normal equations would otherwise lose the trajectory in the offset
    c = mu_s[:, :D].mean(axis=0)
    rhs = PtW @ (mu_s.reshape(-1) - _constant_features(c, T, C, dt, border))
    bw = D * C - 1 if C > 1 else D - 1
    n = D * T
    ab = np.zeros((bw + 1, n))  # upper banded storage for cholesky_banded
    for u in range(bw + 1):
        ab[bw - u, u:] = H.diagonal(u)
    U = scipy.linalg.cholesky_banded(ab, lower=False)
    x_hat = scipy.linalg.cho_solve_banded((U, False), rhs).reshape(T, D) + c  # eq. 36
    # per-step covariance blocks: solve H Z = E_t for the D unit vectors of every step at once
    Sigma = scale * scipy.linalg.cho_solve_banded((U, False), np.eye(n))
    Sigma = 0.5 * (Sigma + Sigma.T)
    idx = np.arange(n).reshape(T, D)
    blocks = Sigma[idx[:, :, None], idx[:, None, :]]
    if full_covariance:
        return x_hat, blocks, Sigma
    return x_hat, blocks


class TrajectoryGMM(Model):
    """A GMM on ``[x, dx, ..., d^{C-1} x]`` whose state sequences give smooth trajectories.

    Args:
        n_components: number of Gaussians K.
        n_derivatives: C, the number of derivatives including the position (C = 3:
            position, velocity, acceleration).
        dt: time step of the demonstrations (s).
        border: border handling of the operator (see :func:`difference_operator`).
        reg: added to every covariance diagonal (squared units of the features; note that
            derivative features have units of ``x / s^c``).
        init, max_iter, tol, random_state: as for :class:`GMM` (default init ``"kbins"``).

    ``gmm_`` is the fitted :class:`GMM` on the features (so ``regress``/``sample`` work on
    it); ``reference(states)`` applies eq. 36.
    """

    def __init__(
        self,
        n_components: int = 1,
        n_derivatives: int = 3,
        dt: float = 0.01,
        border: str = "shift",
        reg: float = 1e-6,
        init: str = "kbins",
        max_iter: int = 100,
        tol: float = 1e-6,
        random_state: int | None = None,
    ) -> None:
        self.n_derivatives = _check_C(n_derivatives)
        self.dt = check_real(dt, "dt", strict=True, unit="s")
        if border not in BORDERS:
            raise InputError(f"border must be one of {BORDERS}, got {border!r}")
        self.border = border
        gmm = self._gmm(n_components, reg, init, max_iter, tol, random_state)  # validates the EM settings
        self.n_components, self.reg, self.init = gmm.n_components, gmm.reg, gmm.init
        self.max_iter, self.tol, self.random_state = gmm.max_iter, gmm.tol, gmm.random_state

    @staticmethod
    def _gmm(
        n_components: int, reg: float, init: str | Mapping[str, Any] | np.ndarray, max_iter: int, tol: float,
        random_state: int | np.random.Generator | None,
    ) -> GMM:
        return GMM(n_components, "full", reg, init, max_iter, tol, random_state)

    def fit(self, demos: Any, lengths: Sequence[int] | None = None) -> TrajectoryGMM:
        """Fit on position demonstrations (list of (T_m, D), or an array with ``lengths``)."""
        seqs = as_sequences(demos, lengths, name="demos", min_length=self.n_derivatives)
        feats = dynamic_features(list(seqs), self.n_derivatives, self.dt, self.border)
        self.gmm_ = self._gmm(self.n_components, self.reg, self.init, self.max_iter, self.tol, self.random_state).fit(feats)
        self.n_features_ = seqs[0].shape[1]
        self._mark_fitted()
        return self

    def states_from_demo(self, demo: Any) -> np.ndarray:
        """Most responsible component at each step of a (T, D) demonstration: a state
        sequence "retrieved from a demonstration" (section 3.6.2)."""
        self._check_fitted()
        return self.gmm_.predict(dynamic_features(demo, self.n_derivatives, self.dt, self.border))

    def trajectory(self, states: Any, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """Eq. 36 for a state sequence: mean (T, D) and per-step covariances (T, D, D)."""
        self._check_fitted()
        out = trajectory_from_states(
            self.gmm_.means_, self.gmm_.covariances_, states, self.dt, self.n_derivatives,
            self.border, scale,
        )
        return out[0], out[1]

    def reference(
        self, T: int | None = None, *, dt: float | None = None, states: Any = None, scale: float = 1.0, reg: float = DEFAULT_REG
    ) -> Reference:
        """A :class:`~occtrl.reference.Reference` on positions from eq. 36 for a state
        sequence (``states`` (T,), e.g. :meth:`states_from_demo` or an HSMM's).

        Args:
            T: number of steps; if given, must equal ``len(states)``.
            dt: time step in s; the model's derivatives are in steps of ``self.dt``, so a
                different ``dt`` is an error (default: ``self.dt``).
            states: the state sequence (required: the features carry no time).
            scale: the factor sigma of eq. 36 on the covariance.
            reg: added to the covariances before inversion, squared units of the positions.
        """
        self._check_fitted()
        if states is None:
            raise InputError("TrajectoryGMM.reference: give the state sequence (states=...), e.g. states_from_demo(demo)")
        s = check_states(states, self.n_components, T=T)
        if dt is not None and not np.isclose(check_real(dt, "dt", strict=True, unit="s"), self.dt, rtol=1e-9, atol=0.0):
            raise InputError(f"reference: dt={dt} s differs from the model's dt={self.dt} s (its derivative features)")
        mean, cov = self.trajectory(s, scale)
        return Reference.from_covariances(mean, cov, reg=reg, states=s, dt=self.dt)

    # ------------------------------------------------------------------ Model hooks
    def _config(self) -> dict[str, Any]:
        return {
            "n_components": self.n_components,
            "n_derivatives": self.n_derivatives,
            "dt": self.dt,
            "border": self.border,
            "reg": self.reg,
            "init": self.init,
            "max_iter": self.max_iter,
            "tol": self.tol,
            "random_state": self.random_state if isinstance(self.random_state, (int, type(None))) else None,
        }

    def _size(self) -> str:
        return f"K={self.n_components}, D={self.n_features_}, C={self.n_derivatives}"

    def _state(self) -> dict[str, np.ndarray]:
        return {f"gmm_{k}": v for k, v in self.gmm_._state().items()}

    def _set_state(self, state: dict[str, np.ndarray]) -> None:
        gmm = self._gmm(self.n_components, self.reg, self.init, self.max_iter, self.tol, self.random_state)
        gmm._set_state({k[4:]: v for k, v in state.items() if k.startswith("gmm_")})
        gmm._mark_fitted()
        self.gmm_ = gmm
        self.n_features_ = gmm.means_.shape[1] // self.n_derivatives
