"""Probabilistic movement primitive (chapter section 3.6.1, eq. 25-31).

Each demo ``m`` is ``xi_m = Psi w_m + eps`` (eq. 27) with ``Psi`` built from K rescaled RBFs
of a phase ``z`` in [0, 1] (eq. 28; ``z = (t - t_0) / duration`` of each demo, so demos of
different lengths and durations share the basis). The weights of every demo are fitted by
ridge regression (eq. 29), a Gaussian ``N(mu_w, Sigma_w)`` is fitted to them with a floor
on its eigenvalues (eq. 25), and trajectories follow ``N(Psi mu_w, Psi Sigma_w Psi^T + lam I)``
(eq. 31).

Weights are ordered as in eq. (28): ``w = [w_1; ...; w_K]`` with ``w_k`` in R^D, i.e.
index ``k * D + d``. Internally the mean is kept as (K, D).

Conditioning on via-points (positions and optionally velocities at given phases, with
their covariances) is a Gaussian update in weight space, so the result is again a ProMP.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from .._validation import as_array, check_count, check_finite, check_real, check_spread
from ..exceptions import InputError
from ..reference import DEFAULT_REG, Reference
from ._trajectories import as_demos
from .base import Model
from .basis import RadialBasis
from .init import as_rng


class ProMP(Model):
    """Probabilistic movement primitive.

    Args:
        n_basis: number K of RBFs per dimension.
        overlap: value of an RBF at its neighbour's centre, in (0, 1).
        ridge: Tikhonov term of the per-demo weight regression (eq. 29), dimensionless
            (the basis is a partition of unity), >= 0.
        min_eigenvalue: floor on the eigenvalues of ``Sigma_w`` (eq. 25), squared units of x.
        noise: observation noise ``lam`` of eq. (27) in squared units of x; None estimates it
            as the mean squared residual of the weight fits.

    Attributes (after ``fit``):
        mean_w: ``mu_w`` flat (K * D,) in eq. (28)'s order; cov_w: ``Sigma_w`` (K D, K D).
        weights_: per-demo weights (M, K * D).
        noise_: ``lam``; duration_: mean demo duration (s); D_: dimension.
    """

    def __init__(
        self,
        n_basis: int = 20,
        overlap: float = 0.5,
        ridge: float = 1e-8,
        min_eigenvalue: float = 1e-6,
        noise: float | None = None,
    ) -> None:
        self.n_basis = check_count(n_basis, "n_basis", minimum=2)
        self.overlap = check_real(overlap, "overlap", strict=True)
        if not self.overlap < 1:
            raise InputError(f"overlap must be in (0, 1), got {overlap!r}")
        self.ridge = check_real(ridge, "ridge")
        self.min_eigenvalue = check_real(min_eigenvalue, "min_eigenvalue", unit="squared units of x")
        self.noise = None if noise is None else check_real(noise, "noise", unit="squared units of x")
        self.basis = RadialBasis.cover(self.n_basis, 0.0, 1.0, self.overlap, normalized=True)
        self._cache: dict[tuple[int, bool], np.ndarray] = {}

    # ------------------------------------------------------------------ basis on a phase grid
    def _grid(self, T: int, derivative: bool = False) -> np.ndarray:
        """Basis (T, K) (or its phase derivative) on ``linspace(0, 1, T)``, cached."""
        key = (T, derivative)
        hit = self._cache.get(key)
        if hit is None:
            z = np.linspace(0.0, 1.0, T)
            hit = self.basis.derivative(z) if derivative else self.basis(z)
            hit.setflags(write=False)
            if len(self._cache) > 32:
                self._cache.clear()
            self._cache[key] = hit
        return hit

    def _phase_basis(self, phase: np.ndarray | int) -> np.ndarray:
        if np.ndim(phase) == 0 and isinstance(phase, (int, np.integer)):
            return self._grid(check_count(phase, "T (phase steps)"))
        z = _phases(phase)
        return self.basis(z)

    # ------------------------------------------------------------------ fit
    def fit(self, demos: Any) -> ProMP:
        """Fit weights per demo (eq. 29, ridge-regularized) and their Gaussian (eq. 25).

        Args:
            demos: :class:`~occtrl.data.Demos`, Demo, (t, x) pairs or (T, D) arrays; lengths
                and durations may differ.

        Raises:
            InputError: NaN, strings or ragged input, a demo with fewer samples than basis
                functions and no ridge, or positions spread beyond the float64 range of
                their squares (see :func:`~occtrl._validation.check_spread`).
        """
        demos = as_demos(demos)
        check_spread(demos.stacked(), "ProMP.fit: demos")  # Sigma_w is in squared units
        K, D, M = self.n_basis, demos.D, len(demos)
        W = np.empty((M, K, D))
        sse, n_res = 0.0, 0
        groups: dict[tuple[int, bytes], list[int]] = {}
        phases = []
        for i, d in enumerate(demos):
            if self.ridge == 0 and d.T < K:
                raise InputError(f"demo {i}: {d.T} samples for {K} weights per dimension; add a ridge term")
            z = (d.t - d.t[0]) / d.duration
            # demos sampled on the same normalized grid share one basis and one factorization
            uniform = bool(np.abs(np.diff(z) - 1.0 / (d.T - 1)).max() < 1e-12)
            key = (d.T, b"" if uniform else z.tobytes())
            groups.setdefault(key, []).append(i)
            phases.append(z)
        for (T, tag), idx in groups.items():
            Phi = self._grid(T) if tag == b"" else self.basis(phases[idx[0]])
            G = Phi.T @ Phi + self.ridge * np.eye(K)
            X = np.hstack([demos[i].x for i in idx])  # (T, len(idx) * D)
            try:
                Wg = cho_solve(cho_factor(G, lower=True), Phi.T @ X)  # eq. (29)
            except np.linalg.LinAlgError:
                raise InputError(f"demo {idx[0]}: the basis Gram matrix is singular; add a ridge term") from None
            R = X - Phi @ Wg
            sse += float((R * R).sum())
            n_res += R.size
            W[idx] = np.moveaxis(Wg.reshape(K, len(idx), D), 1, 0)
        flat = W.reshape(M, K * D)  # eq. (28) order: k * D + d
        self.weights_ = flat
        self.mean_w = flat.mean(axis=0)
        cov = np.cov(flat, rowvar=False) if M > 1 else np.zeros((K * D, K * D))
        self.cov_w = self._floor(np.atleast_2d(cov))
        self.noise_ = float(sse / max(n_res, 1)) if self.noise is None else float(self.noise)
        self.duration_ = float(np.mean([d.duration for d in demos]))
        self.T_ = int(round(np.mean([d.T for d in demos])))
        self.D_ = D
        self._mark_fitted()
        return self

    def _floor(self, cov: np.ndarray) -> np.ndarray:
        """Eigenvalues floored at ``min_eigenvalue`` (eq. 25)."""
        lam, V = np.linalg.eigh(0.5 * (cov + cov.T))
        lam = np.maximum(lam, self.min_eigenvalue)
        return (V * lam) @ V.T

    # ------------------------------------------------------------------ distributions
    @property
    def mean_weights(self) -> np.ndarray:
        """``mu_w`` as (K, D)."""
        self._check_fitted()
        return self.mean_w.reshape(self.n_basis, self.D_)

    def mean(self, phase: np.ndarray | int | None = None) -> np.ndarray:
        """Mean trajectory ``Psi mu_w`` (eq. 31), shape (T, D).

        Args:
            phase: phases in [0, 1] (T,), or an integer T for ``linspace(0, 1, T)``
                (default: the demos' length).
        """
        self._check_fitted()
        Phi = self._phase_basis(self.T_ if phase is None else phase)
        return Phi @ self.mean_weights

    def _cov_blocks(self, Phi: np.ndarray, cov_w: np.ndarray, dims: list[tuple[int, int]]) -> dict[tuple[int, int], np.ndarray]:
        D = self.D_
        out = {}
        for d, e in dims:
            C = cov_w[d::D, e::D]  # (K, K) block of weights of dims d and e
            out[(d, e)] = np.einsum("tk,tk->t", Phi @ C, Phi)
        return out

    def mean_var(self, phase: np.ndarray | int | None = None, noise: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Mean (T, D) and marginal variances (T, D) of eq. (31) (``+ lam`` when ``noise``)."""
        self._check_fitted()
        Phi = self._phase_basis(self.T_ if phase is None else phase)
        blocks = self._cov_blocks(Phi, self.cov_w, [(d, d) for d in range(self.D_)])
        var = np.column_stack([blocks[(d, d)] for d in range(self.D_)])
        if noise:
            var = var + self.noise_
        return Phi @ self.mean_weights, var

    def mean_cov(self, phase: np.ndarray | int | None = None, noise: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Mean (T, D) and per-step covariances (T, D, D) of eq. (31)."""
        self._check_fitted()
        Phi = self._phase_basis(self.T_ if phase is None else phase)
        D = self.D_
        blocks = self._cov_blocks(Phi, self.cov_w, [(d, e) for d in range(D) for e in range(d, D)])
        cov = np.empty((Phi.shape[0], D, D))
        for (d, e), v in blocks.items():
            cov[:, d, e] = v
            cov[:, e, d] = v
        if noise:
            cov = cov + self.noise_ * np.eye(D)
        return Phi @ self.mean_weights, cov

    def trajectory_distribution(self, phase: np.ndarray | int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The full Gaussian of eq. (31): mean (T D,) and covariance (T D, T D), time-major."""
        self._check_fitted()
        Phi = self._phase_basis(self.T_ if phase is None else phase)
        Psi = np.kron(Phi, np.eye(self.D_))  # eq. (28)
        return Psi @ self.mean_w, Psi @ self.cov_w @ Psi.T + self.noise_ * np.eye(Psi.shape[0])

    # ------------------------------------------------------------------ conditioning
    def condition(
        self,
        phase: float | np.ndarray,
        x: np.ndarray | None = None,
        cov: np.ndarray | None = None,
        dx: np.ndarray | None = None,
        dx_cov: np.ndarray | None = None,
    ) -> ProMP:
        """A new ProMP conditioned on via-points (Gaussian conditioning in weight space).

        Args:
            phase: P phases in [0, 1], scalar or (P,).
            x: positions, shape (D,) or (P, D) (None: no position constraint).
            cov: their covariances, (D, D) or (P, D, D), squared units; None: exact (1e-12).
                An infinite variance removes that coordinate (no information): the prior
                comes back when every variance is infinite.
            dx: optional velocities (units/s, on the demos' mean duration), (D,) or (P, D).
            dx_cov: their covariances, like ``cov``.

        Returns:
            a new ProMP with the posterior ``N(mu_w', Sigma_w')``.

        Raises:
            InputError: phase outside [0, 1], NaN, wrong shapes, nothing to condition on.
        """
        self._check_fitted()
        z = _phases(phase)
        P, D = z.size, self.D_
        if x is None and dx is None:
            raise InputError("condition: give positions x and/or velocities dx")
        rows, ys, covs = [], [], []
        if x is not None:
            rows.append(np.kron(self.basis(z), np.eye(D)).reshape(P, D, -1))
            ys.append(_points(x, P, D, "x"))
            covs.append(_covs(cov, P, D, "cov"))
        if dx is not None:
            dPhi = self.basis.derivative(z) / self.duration_  # d/dt = (d/dz) / duration
            rows.append(np.kron(dPhi, np.eye(D)).reshape(P, D, -1))
            ys.append(_points(dx, P, D, "dx"))
            covs.append(_covs(dx_cov, P, D, "dx_cov"))
        H = np.concatenate(rows, axis=0).reshape(-1, self.n_basis * D)
        y = np.concatenate(ys, axis=0).reshape(-1)
        Sy = _block_diag(np.concatenate(covs, axis=0))
        keep = np.isfinite(np.diag(Sy))  # infinite variance: no information on that row
        new = self._copy()
        if not keep.any():
            return new
        H, y, Sy = H[keep], y[keep], Sy[np.ix_(keep, keep)]
        if not np.isfinite(Sy).all():
            raise InputError("condition: covariances must be finite apart from infinite variances")
        SH = self.cov_w @ H.T  # (KD, n)
        S = H @ SH + Sy
        try:
            c = cho_factor(0.5 * (S + S.T), lower=True)
        except np.linalg.LinAlgError:
            raise InputError("condition: the via-point covariance is not positive definite") from None
        new.mean_w = self.mean_w + SH @ cho_solve(c, y - H @ self.mean_w)
        C = self.cov_w - SH @ cho_solve(c, SH.T)
        new.cov_w = 0.5 * (C + C.T)
        return new

    def _copy(self) -> ProMP:
        new = ProMP(self.n_basis, self.overlap, self.ridge, self.min_eigenvalue, self.noise)
        new._cache = self._cache  # same basis: share the evaluated grids
        new.mean_w, new.cov_w, new.weights_ = self.mean_w.copy(), self.cov_w.copy(), self.weights_
        new.noise_, new.duration_, new.T_, new.D_ = self.noise_, self.duration_, self.T_, self.D_
        new._mark_fitted()
        return new

    # ------------------------------------------------------------------ sampling and reference
    def sample(
        self, n: int = 1, phase: np.ndarray | int | None = None, random_state: np.random.Generator | int | None = None, noise: bool = False
    ) -> np.ndarray:
        """Trajectories ``Psi w`` with ``w ~ N(mu_w, Sigma_w)`` (eq. 26), shape (n, T, D).

        Args:
            n: number of trajectories.
            phase: phases (T,) in [0, 1] or an integer T (default: the demos' length).
            random_state: seed or ``numpy.random.Generator``.
            noise: add the observation noise ``lam`` of eq. (27).
        """
        self._check_fitted()
        n = check_count(n, "n")
        rng = as_rng(random_state)
        lam, V = np.linalg.eigh(self.cov_w)
        Wn = self.mean_w + (rng.standard_normal((n, lam.size)) * np.sqrt(np.clip(lam, 0, None))) @ V.T
        Phi = self._phase_basis(self.T_ if phase is None else phase)
        out = np.einsum("tk,nkd->ntd", Phi, Wn.reshape(n, self.n_basis, self.D_))
        if noise:
            out = out + np.sqrt(self.noise_) * rng.standard_normal(out.shape)
        return out

    def reference(self, T: int | None = None, *, dt: float | None = None, order: int = 1, reg: float = DEFAULT_REG) -> Reference:
        """Mean and full precision per step for LQT (minimal intervention).

        Args:
            T: number of steps over the phase [0, 1] (default: the demos' length), >= 2.
            dt: time step in s (default: the demos' mean duration over ``T - 1`` steps);
                the movement then lasts ``dt (T - 1)``, which scales the velocities.
            order: 1 for positions (n = D); 2 for ``[x, dx]`` (n = 2 D), with the joint
                position-velocity covariance ``[Phi_t; dPhi_t / duration] Sigma_w [...]^T``.
            reg: added to the covariances before inversion (squared units).
        """
        self._check_fitted()
        T = self.T_ if T is None else check_count(T, "T", minimum=2)
        dt = self.duration_ / (T - 1) if dt is None else check_real(dt, "dt", strict=True, unit="s")
        duration = dt * (T - 1)
        if order == 1:
            mu, cov = self.mean_cov(T)
            return Reference.from_covariances(mu, cov, reg=reg, dt=dt)
        if order != 2:
            raise InputError(f"order must be 1 or 2, got {order!r}")
        Phi, dPhi = self._grid(T), self._grid(T, derivative=True)
        D, K = self.D_, self.n_basis
        H = np.concatenate(
            [np.kron(Phi, np.eye(D)).reshape(T, D, K * D), np.kron(dPhi / duration, np.eye(D)).reshape(T, D, K * D)], axis=1
        )  # (T, 2D, KD)
        mu = H @ self.mean_w
        cov = H @ self.cov_w @ np.swapaxes(H, 1, 2)
        cov[:, :D, :D] += self.noise_ * np.eye(D)
        return Reference.from_covariances(mu, cov, reg=reg, dt=dt)

    # ------------------------------------------------------------------ persistence
    def _config(self) -> dict[str, Any]:
        return {"n_basis": self.n_basis, "overlap": self.overlap, "ridge": self.ridge,
                "min_eigenvalue": self.min_eigenvalue, "noise": self.noise}

    def _state(self) -> dict[str, np.ndarray]:
        return {"mean_w": self.mean_w, "cov_w": self.cov_w, "weights": self.weights_, "noise_": np.array(self.noise_),
                "duration": np.array(self.duration_), "T": np.array(self.T_), "D": np.array(self.D_)}

    def _set_state(self, state: dict[str, np.ndarray]) -> None:
        self.mean_w, self.cov_w, self.weights_ = state["mean_w"], state["cov_w"], state["weights"]
        self.noise_, self.duration_ = float(state["noise_"]), float(state["duration"])
        self.T_, self.D_ = int(state["T"]), int(state["D"])

    def _size(self) -> str:
        return f"D={self.D_}, {self.n_basis * self.D_} weights, noise={self.noise_:.3g}"


def _phases(phase: Any) -> np.ndarray:
    z = np.atleast_1d(as_array(phase, "phase"))
    if z.ndim != 1:
        raise InputError(f"phase: expected a scalar or (P,), got shape {z.shape}")
    check_finite(z, "phase")
    bad = (z < 0) | (z > 1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputError(f"phase: via-point {i} has phase {z[i]}, outside [0, 1]")
    return z


def _points(v: Any, P: int, D: int, name: str) -> np.ndarray:
    a = as_array(v, name)
    if a.shape == (D,):
        a = np.broadcast_to(a, (P, D))
    if a.shape != (P, D):
        raise InputError(f"{name}: expected shape ({D},) or ({P}, {D}), got {a.shape}")
    check_finite(a, name)
    return a


def _covs(c: Any, P: int, D: int, name: str) -> np.ndarray:
    if c is None:
        return np.broadcast_to(1e-12 * np.eye(D), (P, D, D))
    a = as_array(c, name)
    if a.ndim == 0:
        a = a * np.eye(D)
    if a.shape == (D, D):
        a = np.broadcast_to(a, (P, D, D))
    if a.shape != (P, D, D):
        raise InputError(f"{name}: expected shape ({D}, {D}) or ({P}, {D}, {D}), got {a.shape}")
    diag = np.diagonal(a, axis1=1, axis2=2)
    free = np.isinf(diag)  # rows/columns of an infinite variance may hold inf * 0 = NaN
    nan = np.isnan(a) & ~(free[:, :, None] | free[:, None, :])
    if nan.any():
        raise InputError(f"{name}: NaN in the covariance of via-point {int(np.argwhere(nan)[0][0])}")
    if (diag < 0).any():
        raise InputError(f"{name}: negative variance")
    return a


def _block_diag(blocks: np.ndarray) -> np.ndarray:
    n, D, _ = blocks.shape
    out = np.zeros((n * D, n * D))
    for i in range(n):
        b = blocks[i].copy()
        inf = np.isinf(np.diag(b))
        b[inf, :] = 0.0
        b[:, inf] = 0.0
        b[inf, inf] = np.inf
        out[i * D:(i + 1) * D, i * D:(i + 1) * D] = b
    return out
