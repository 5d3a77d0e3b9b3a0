"""Diffeomorphic dynamical system (chapter section 3.8, Fig. 4 last column; Perrin &
Schlehuber-Caissier 2016, "Fast diffeomorphic matching to learn globally asymptotically
stable nonlinear dynamical systems").

A smooth diffeomorphism ``Phi`` is built as a composition of locally weighted translations

    psi_j(z) = z + exp(-rho_j^2 |z - c_j|^2) v_j,

chosen greedily so that ``Phi`` maps the straight line from the demonstration's start to the
target onto the demonstration. Each ``psi_j`` is a diffeomorphism when
``rho_j |v_j| < sqrt(e / 2)`` (its Jacobian ``I + v_j grad k_j^T`` has determinant
``1 + grad k_j . v_j >= 1 - rho_j |v_j| sqrt(2/e) > 0``), so ``Phi`` is one too. The line is an
orbit of the canonical system ``zdot = -z``; the learned system is its pull-back

    xdot = J_Phi(z) zdot(z),    z = Phi^{-1}(x - x*),

globally asymptotically stable with Lyapunov function ``V(x) = |Phi^{-1}(x - x*)|^2``.

Two extensions of the canonical system keep ``V`` decreasing:

- a speed profile ``zdot = -sigma(|z|) z`` with ``sigma > 0`` learned from the demos' speeds
  (log-RBF regression in ``|z|``), so that the reproduction also matches the velocities;
- the chapter's modulation of how strongly perturbed states come back to the demonstration:
  ``zdot = -sigma z - lambda (I - u u^T) z`` pulls states towards the line (direction ``u``)
  that ``Phi`` maps onto the demonstration, with the return gain ``lambda >= 0`` in 1/s
  (``lambda = 0``: perturbed states follow their own straight orbit, the original method).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .._validation import check_count, check_real
from ..data import Demo, Demos
from ..exceptions import InputError
from ._norms import norms
from .policy import Policy, Rollout, ode_step
from .training_data import training_data

_SQRT_E_2 = float(np.sqrt(np.e / 2.0))  # invertibility bound on rho |v|


def _kernel(z: np.ndarray, c: np.ndarray, rho: float) -> np.ndarray:
    return np.exp(-(rho**2) * ((z - c) ** 2).sum(-1))


class DiffeomorphicDS(Policy):
    """Diffeomorphic matching of the canonical system ``zdot = -z`` onto the demonstrations.

    Args:
        n_iter: number of local translations (at most; fewer when the match is reached).
        beta: fraction of the worst residual corrected by each translation, in (0, 1].
        n_points: samples of the mean demonstration that are matched.
        safety: ``rho |v| <= safety * sqrt(e/2)``, in (0, 1): margin on invertibility.
        speed: ``"profile"`` (learned sigma(|z|)) or ``"constant"`` (one fitted rate).
        return_gain: ``lambda`` in 1/s, how strongly perturbed states return to the
            demonstration (0 = the original radial canonical system).
        n_speed_basis: RBFs of the log speed profile.
        tol: stop adding translations when the largest residual is below ``tol`` times the
            bounding-box diagonal.
    """

    has_energy = True

    def __init__(
        self,
        n_iter: int = 150,
        beta: float = 0.5,
        n_points: int = 100,
        safety: float = 0.9,
        speed: str = "profile",
        return_gain: float = 0.0,
        n_speed_basis: int = 12,
        tol: float = 1e-4,
    ) -> None:
        if not 0 < check_real(safety, "safety", strict=True) < 1:
            raise InputError(f"safety must be in (0, 1), got {safety}")
        if speed not in ("profile", "constant"):
            raise InputError(f"speed must be 'profile' or 'constant', got {speed!r}")
        return_gain = check_real(return_gain, "return_gain", unit="1/s")
        self.n_iter, self.n_points = check_count(n_iter, "n_iter", maximum=10**5), check_count(n_points, "n_points", minimum=2)
        # beta: the fraction of the remaining distance a step removes (below 1e-6 no step moves)
        self.beta, self.safety = check_real(beta, "beta", minimum=1e-6, maximum=1.0), float(safety)
        self.speed, self.return_gain = speed, float(return_gain)
        self.n_speed_basis, self.tol = check_count(n_speed_basis, "n_speed_basis"), check_real(tol, "tol")

    def _config(self) -> dict[str, Any]:
        return dict(n_iter=self.n_iter, beta=self.beta, n_points=self.n_points, safety=self.safety, speed=self.speed,
                    return_gain=self.return_gain, n_speed_basis=self.n_speed_basis, tol=self.tol)

    def _state(self) -> dict[str, np.ndarray]:
        return dict(attractor=self.attractor, centers=self.centers_, vectors=self.vectors_, rhos=self.rhos_,
                    direction=self.direction_, speed_w=self.speed_w_, speed_c=self.speed_c_, speed_h=np.array(self.speed_h_),
                    reference=self.reference_, speed_log_range=self.speed_log_range_, scale=np.array(self.scale_))

    def _set_state(self, s: dict[str, np.ndarray]) -> None:
        self.attractor, self.centers_, self.vectors_, self.rhos_ = s["attractor"], s["centers"], s["vectors"], s["rhos"]
        self.direction_, self.speed_w_, self.speed_c_ = s["direction"], s["speed_w"], s["speed_c"]
        self.speed_h_, self.reference_ = float(s["speed_h"]), s["reference"]
        self.speed_log_range_ = s["speed_log_range"]
        self.scale_ = float(s["scale"])

    # -- the diffeomorphism: public in data units relative to the target, stored normalized
    def forward(self, z: np.ndarray, jacobian: bool = False) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """``Phi(z)`` for points relative to the target, shape (N, D) [and ``J_Phi`` (N, D, D)]."""
        self._check_fitted()
        out = self._forward_n(np.asarray(z, dtype=float) / self.scale_, jacobian)
        return (out[0] * self.scale_, out[1]) if jacobian else out * self.scale_

    def inverse(self, y: np.ndarray, iters: int = 50) -> np.ndarray:
        """``Phi^{-1}(y)`` for points relative to the target, shape (N, D)."""
        self._check_fitted()
        return self._inverse_n(np.asarray(y, dtype=float) / self.scale_, iters) * self.scale_

    def _forward_n(self, z: np.ndarray, jacobian: bool = False) -> Any:
        """``Phi`` in normalized units (lengths over ``scale_``)."""
        y = np.array(z, dtype=float)
        J = np.broadcast_to(np.eye(y.shape[1]), (y.shape[0], y.shape[1], y.shape[1])).copy() if jacobian else None
        for c, v, rho in zip(self.centers_, self.vectors_, self.rhos_):
            k = _kernel(y, c, rho)
            if jacobian:
                grad = (-2.0 * rho**2 * k)[:, None] * (y - c)  # (N, D)
                Jj = np.eye(y.shape[1])[None] + v[None, :, None] * grad[:, None, :]
                J = Jj @ J
            y = y + k[:, None] * v
        return (y, J) if jacobian else y

    def _inverse_n(self, y: np.ndarray, iters: int = 50) -> np.ndarray:
        """``Phi^{-1}`` in normalized units.

        Each translation is inverted along its direction: ``z = y - t v`` with ``t`` the
        unique root in [0, 1] of ``t = k(y - t v)`` (monotone since ``rho |v| < sqrt(e/2)``),
        by safeguarded Newton steps.
        """
        z = np.array(y, dtype=float)
        for c, v, rho in zip(self.centers_[::-1], self.vectors_[::-1], self.rhos_[::-1]):
            d = z - c
            t = _kernel(z, c, rho)
            for _ in range(iters):
                r = d - t[:, None] * v
                k = np.exp(-(rho**2) * (r**2).sum(-1))
                g = t - k
                dg = 1.0 - k * 2.0 * rho**2 * (r @ v)
                step = g / dg
                t = np.clip(t - step, 0.0, 1.0)
                if np.abs(step).max() < 1e-14:
                    break
            z = d - t[:, None] * v + c
        return z

    # -- canonical system in z
    def _sigma(self, r: np.ndarray) -> np.ndarray:
        phi = np.exp(-0.5 * ((r[:, None] - self.speed_c_[None]) / self.speed_h_) ** 2)
        log_s = self.speed_w_[0] + phi @ self.speed_w_[1:]
        return np.exp(np.clip(log_s, self.speed_log_range_[0], self.speed_log_range_[1]))

    def _zdot(self, z: np.ndarray) -> np.ndarray:
        zd = -self._sigma(np.linalg.norm(z, axis=1))[:, None] * z
        if self.return_gain > 0:
            u = self.direction_
            zd -= self.return_gain * (z - np.outer(z @ u, u))
        return zd

    # -- fit
    def fit(self, demos: Demos | Sequence[Demo], target: np.ndarray | None = None, shift: bool = False) -> DiffeomorphicDS:
        """Match the line from start to target onto the mean of the demonstrations.

        Args:
            demos: demonstrations ending at a common target (see :func:`training_data`).
            target: attractor (D,), default the mean end point.
            shift: translate demos that do not end at the target (with a warning).
        """
        data = training_data(demos, target, shift=shift)
        tgt = data.target
        norm, self.scale_ = data.normalized()  # the matching runs on lengths near 1
        demos = [demos] if isinstance(demos, Demo) else list(demos)
        # mean demonstration, time-normalised, relative to the target, normalized
        Y = np.mean([(d.resample(self.n_points).x - (d.x[-1] - tgt if shift else 0.0) - tgt) / self.scale_ for d in demos], axis=0)
        Y[-1] = 0.0
        seg = np.linalg.norm(np.diff(Y, axis=0), axis=1)
        s = np.r_[0.0, np.cumsum(seg)] / max(seg.sum(), 1e-300)
        scale = norm.scale
        if np.linalg.norm(Y[0]) < 1e-9 * scale:
            raise InputError("DiffeomorphicDS: the mean demonstration starts at the target")
        X = Y[0][None] * (1.0 - s)[:, None]  # the line, with the demo's arc-length spacing
        centers, vectors, rhos = [], [], []
        for _ in range(self.n_iter):
            err = Y - X
            nrm = np.linalg.norm(err, axis=1)
            m = int(np.argmax(nrm))
            if nrm[m] < self.tol * scale:
                break
            c, v = X[m].copy(), self.beta * err[m]
            rho_max = self.safety * _SQRT_E_2 / np.linalg.norm(v)
            cand = rho_max * np.logspace(np.log10(min(1.0, 0.05 / (scale * rho_max))), 0.0, 40)
            k = np.exp(-(cand[:, None] ** 2) * ((X - c) ** 2).sum(-1)[None])  # (R, P)
            loss = ((Y[None] - X[None] - k[:, :, None] * v) ** 2).sum((1, 2))
            r = int(np.argmin(loss))
            X = X + k[r][:, None] * v
            centers.append(c), vectors.append(v), rhos.append(float(cand[r]))
        self.attractor = tgt
        self.centers_ = np.array(centers).reshape(-1, data.D)
        self.vectors_ = np.array(vectors).reshape(-1, data.D)
        self.rhos_ = np.array(rhos)
        # keep the target fixed: Phi(0) = 0 by one last, very local translation
        p0 = self._forward_n(np.zeros((1, data.D)))[0]
        if np.linalg.norm(p0) > 1e-12 * scale:
            v = -p0
            self.centers_ = np.vstack([self.centers_, p0])
            self.vectors_ = np.vstack([self.vectors_, v])
            self.rhos_ = np.r_[self.rhos_, self.safety * _SQRT_E_2 / np.linalg.norm(v)]
        self.direction_ = Y[0] / np.linalg.norm(Y[0])
        self.reference_ = Y * self.scale_ + tgt
        self._fit_speed(norm, float(np.linalg.norm(Y[0])))
        self._mark_fitted()
        return self

    def _fit_speed(self, data: Any, r0: float) -> None:
        """Radial rate sigma(|z|) > 0 in 1/s fitted on the demos' velocities (normalized
        ``data``; ``r0``: the normalized distance of the mean demo's start).

        With ``a_n = J_Phi(z_n) z_n`` the model's velocity is ``-sigma a_n``; on bins of
        ``r = |z|`` the least-squares rate is ``sum -a.xdot / sum a.a``, then ``log sigma`` is
        smoothed by ridge regression on Gaussian RBFs of ``r`` and kept within
        [10 %, 300 %] of the median bin rate, so the system never stalls (the smoother
        alone can dip far below the data between bins).
        """
        x = data.x - data.target
        keep = np.linalg.norm(x, axis=1) > 1e-3 * data.scale
        z = self._inverse_n(x[keep])
        _, J = self._forward_n(z, jacobian=True)
        a = np.einsum("nij,nj->ni", J, z)
        num, den = -(a * data.xdot[keep]).sum(1), (a * a).sum(1)
        r = np.linalg.norm(z, axis=1)
        rmax = 1.05 * max(r0, float(r.max()))
        if self.speed == "constant":
            self.speed_c_, self.speed_h_ = np.zeros(0), 1.0
            self.speed_w_ = np.array([np.log(max(num.sum() / den.sum(), 1e-6))])
            self.speed_log_range_ = np.array([-np.inf, np.inf])
            return
        B = self.n_speed_basis
        edges = np.linspace(0.0, rmax, 3 * B + 1)
        idx = np.clip(np.digitize(r, edges) - 1, 0, 3 * B - 1)
        nb = np.bincount(idx, num, 3 * B)
        db = np.bincount(idx, den, 3 * B)
        ok = db > 0
        rate = np.where(ok, nb / np.where(ok, db, 1.0), np.nan)
        med = float(np.nanmedian(rate[rate > 0])) if np.any(rate > 0) else 1.0
        rate = np.clip(np.where(ok, rate, med), 0.1 * med, 3.0 * med)
        self.speed_log_range_ = np.log([0.1 * med, 3.0 * med])
        rc = 0.5 * (edges[1:] + edges[:-1])
        self.speed_c_ = np.linspace(0.0, rmax, B)
        self.speed_h_ = float(self.speed_c_[1] - self.speed_c_[0]) if B > 1 else rmax
        phi = np.exp(-0.5 * ((rc[:, None] - self.speed_c_[None]) / self.speed_h_) ** 2)
        wgt = np.sqrt(np.bincount(idx, minlength=3 * B) + 1.0)
        w0 = float(np.log(med))
        A = phi * wgt[:, None]
        w = np.linalg.solve(A.T @ A + 1e-1 * np.eye(B), A.T @ ((np.log(rate) - w0) * wgt))
        self.speed_w_ = np.r_[w0, w]

    # -- policy
    def _velocity(self, x: np.ndarray) -> np.ndarray:
        z = self._inverse_n((x - self.attractor) / self.scale_)
        _, J = self._forward_n(z, jacobian=True)
        return self.scale_ * np.einsum("nij,nj->ni", J, self._zdot(z))

    def _energy(self, x: np.ndarray) -> np.ndarray:
        """``V = |Phi^{-1}(x - x*)|^2`` in normalized units (lengths over ``scale_``)."""
        z = self._inverse_n((x - self.attractor) / self.scale_)
        return (z**2).sum(1)

    def jacobian_determinant(self, z: np.ndarray) -> np.ndarray:
        """``det J_Phi(z)`` at points relative to the target (N, D) -> (N,)."""
        self._check_fitted()
        return np.linalg.det(self._forward_n(np.asarray(z, float) / self.scale_, jacobian=True)[1])

    def _zstep(self, z: np.ndarray, dt: float, method: str) -> np.ndarray:
        return ode_step(self._zdot, z, dt, method)

    def _final_state(self, x: np.ndarray, dt: float, T: int, method: str) -> np.ndarray:
        """Integrated in z like :meth:`rollout`, mapped back once at the end."""
        z = self._inverse_n((x - self.attractor) / self.scale_)
        for _ in range(T):
            z = self._zstep(z, dt, method)
        return self._forward_n(z) * self.scale_ + self.attractor

    def _integrate(self, x: np.ndarray, dt: float, T: int, tol: float, stop: bool, method: str) -> Rollout:
        """Integrate in z (one inverse at the start, no inverse per step), map with Phi."""
        N0, D = x.shape
        z = self._inverse_n((x - self.attractor) / self.scale_)
        xs = np.empty((T + 1, N0, D))
        xs[0] = x
        dist = norms(x - self.attractor, axis=1)
        done = dist < tol
        steps = np.where(done, 0, T)
        s, chunk = 0, 50
        while s < T:
            n = min(chunk, T - s)
            zs = np.empty((n, N0, D))
            for i in range(n):
                z = self._zstep(z, dt, method)
                zs[i] = z
            xc = self._forward_n(zs.reshape(-1, D)).reshape(n, N0, D) * self.scale_ + self.attractor
            d = norms(xc - self.attractor, axis=2)  # (n, N0)
            inside = d < tol
            for i in range(n):  # freeze the starts that have converged (cheap: n x N0 flags)
                if stop:
                    xc[i, done] = xs[s + i, done] if i == 0 else xc[i - 1, done]
                new = inside[i] & ~done
                steps[new] = s + i + 1
                done |= new
            xs[s + 1 : s + n + 1] = xc
            s += n
            if stop and done.all():
                last = int(steps.max())
                xs = xs[: last + 1]
                break
        else:
            xs = xs[: s + 1]
        S = xs.shape[0] - 1
        steps = np.minimum(steps, S)
        final = norms(xs[-1] - self.attractor, axis=1)
        converged = done.copy() if stop else final < tol
        return Rollout(dt * np.arange(S + 1), xs, converged, steps, final, np.full(N0, np.nan))
