"""CLF-DM: control-Lyapunov-function-based dynamic movements (chapter section 3.8, Fig. 4
fourth column; Khansari-Zadeh & Billard 2014).

Three steps, as in the chapter:

1. learn a Lyapunov function ``V`` from the demonstrations (:class:`~occtrl.ds.lyapunov.WSAQF`,
   a constrained optimization solved by IPOPT);
2. regress the (unstable) motion ``xdot = f_hat(x)`` by GMR on ``[x, xdot]`` (eq. 45);
3. at run time, correct ``f_hat`` by the smallest ``u`` such that ``Vdot <= -rho(|x - x*|)``:

       min_u |u|^2  s.t.  grad V^T (f_hat + u) <= -rho,

   whose solution is closed form: ``u = -max(0, grad V^T f_hat + rho) grad V / |grad V|^2``,
   with ``rho(r) = rho0 (1 - exp(-kappa0 r))``.

The GMR does not vanish at the target (on LASA ``f_hat(x*)`` is the speed at which the demos
arrive, up to 40 mm/s), so the corrected field alone tends to a non-zero, direction-dependent
limit there: ``x*`` is not an equilibrium of it in any neighbourhood, and a fixed-step
rollout circles the target instead of settling on it. Before the correction, ``f_hat`` is
therefore blended into the stable linear system ``-k (x - x*)`` near the target,

    f_hat <- (1 - w) f_hat - w k (x - x*),    w = exp(-|x - x*|^2 / (2 sigma^2)),

with ``sigma`` the settling radius and ``k = |f_hat(x*)| / sigma`` (the arrival speed is kept
at ``|x - x*| = sigma``). The linear term descends V everywhere (for the WSAQF,
``grad V(x)^T (x - x*) > 0`` for ``x != x*``), the correction still enforces
``Vdot <= -rho``, and the field is now continuous with ``f(x*) = 0``: the target is a locally
exponentially stable equilibrium (rate ``k`` near it).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .._validation import check_count, check_real
from ..data import Demo, Demos
from ._norms import norms
from .gmr_ds import LinearMixture, fit_joint_gmm
from .lyapunov import WSAQF
from .policy import Policy
from .training_data import training_data


class CLFDM(Policy):
    """GMR corrected online by a learned control Lyapunov function.

    Args:
        n_components: K of the GMR.
        n_asym: L, asymmetric terms of the Lyapunov function.
        rho_margin: ``rho0`` as a fraction of the median speed of the demonstrations.
        kappa0: ``rho`` saturates over ``1 / kappa0`` of the data's RMS distance to the target.
        w: reward of descending directions in the Lyapunov objective.
        reg: covariance regularization of the GMM, in squared data units (10 mm^2 on LASA:
            wider components give smoother GMR far from the data, which the correction
            cannot repair, for a small loss of accuracy on it).
        subsample: keep every ``subsample``-th sample of each demo.
        random_state: seed of the GMM.
        max_iter: IPOPT iterations of the Lyapunov learning.
        trace_max: bound on the traces of the asymmetric terms' matrices (normalized units).
            Larger bounds let V grow narrow valleys (creases where an asymmetric term
            switches on) that a fixed-step Euler rollout bounces across instead of sliding
            down: 2- to 5-cycles 3-12 mm from the target. Measured on the 30 LASA shapes
            (55 starts each, the demos' step, 30 demo lengths) with unbounded centers: every
            start settles on 29 shapes with 1 (Khamesh 48/55), on 27 with 2, Leaf_2 0/55
            with 3; the test velocity error is the same to 1 %. With ``mu_max = 3`` every
            start settles on all 30 (mean test RMSE on the 26 single-pattern shapes 4.07
            against 4.11 mm/s unbounded); ``mu_max = 1`` broke BendedLine (25/48) and
            DoubleBendedLine (0/48: a degenerate ``P^0`` and a 2-cycle 14 mm out).
        mu_max: bound on the centers of the asymmetric terms, as a multiple of the data's
            largest distance to the target (:meth:`WSAQF.fit`; ``np.inf``: the original
            method, where Khamesh's V grew a wall that 7 of 48 Euler rollouts cycle across).
        lyapunov_subsample: further subsampling of the training points for the Lyapunov
            learning (its cost is linear in the points).
        settle_radius: ``sigma`` of the blend into the linear system near the target (module
            docstring), as a fraction of the data's RMS distance to the target; 0 turns the
            blend off (the original method: no equilibrium near the target).
    """

    has_energy = True

    def __init__(
        self,
        n_components: int = 5,
        n_asym: int = 3,
        rho_margin: float = 0.1,
        kappa0: float = 10.0,
        w: float = 1e-4,
        reg: float = 10.0,
        subsample: int = 5,
        random_state: int | None = 0,
        max_iter: int = 300,
        trace_max: float = 1.0,
        lyapunov_subsample: int = 4,
        settle_radius: float = 0.05,
        mu_max: float = 3.0,
    ) -> None:
        rho_margin, kappa0 = check_real(rho_margin, "rho_margin", strict=True), check_real(kappa0, "kappa0", strict=True)
        self.settle_radius = check_real(settle_radius, "settle_radius", unit="fraction of the RMS distance to the target")
        self.n_components, self.n_asym = check_count(n_components, "n_components"), check_count(n_asym, "n_asym", minimum=0, maximum=50)
        self.rho_margin, self.kappa0 = rho_margin, kappa0
        self.w, self.reg, self.random_state = check_real(w, "w"), check_real(reg, "reg"), random_state
        self.subsample, self.max_iter = check_count(subsample, "subsample"), check_count(max_iter, "max_iter", maximum=10**6)
        self.trace_max = check_real(trace_max, "trace_max", strict=True)
        self.lyapunov_subsample = check_count(lyapunov_subsample, "lyapunov_subsample")
        self.mu_max = float(mu_max)

    def _config(self) -> dict[str, Any]:
        return dict(n_components=self.n_components, n_asym=self.n_asym, rho_margin=self.rho_margin, kappa0=self.kappa0,
                    w=self.w, reg=self.reg, subsample=self.subsample, random_state=self.random_state, max_iter=self.max_iter,
                    trace_max=self.trace_max, lyapunov_subsample=self.lyapunov_subsample, settle_radius=self.settle_radius,
                    mu_max=self.mu_max)

    def _state(self) -> dict[str, np.ndarray]:
        m = self.mixture_
        return dict(attractor=self.attractor, priors=m.priors, means=m.means, covariances=m.covariances, A=m.A, b=m.b,
                    P=self.lyapunov_.P, mu=self.lyapunov_.mu, scale=np.array(self.scale_), rho0=np.array(self.rho0_),
                    settle=np.array([self.settle_sigma_, self.settle_gain_]))

    def _set_state(self, s: dict[str, np.ndarray]) -> None:
        self.attractor = s["attractor"]
        self.mixture_ = LinearMixture(s["priors"], s["means"], s["covariances"], s["A"], s["b"])
        self.lyapunov_ = WSAQF(s["P"], s["mu"])
        self.scale_, self.rho0_ = float(s["scale"]), float(s["rho0"])
        self.settle_sigma_, self.settle_gain_ = (float(v) for v in s["settle"])

    def fit(self, demos: Demos | Sequence[Demo], target: np.ndarray | None = None, shift: bool = False) -> CLFDM:
        """Learn V (normalized coordinates), then the GMR (see :func:`training_data`)."""
        data = training_data(demos, target, subsample=self.subsample, shift=shift)
        norm, self.scale_ = data.normalized()  # V and the GMR live in these units
        q = self.lyapunov_subsample
        self.lyapunov_ = WSAQF.fit(norm.x[::q], norm.xdot[::q], self.n_asym, self.w, max_iter=self.max_iter, trace_max=self.trace_max,
                                   mu_max=self.mu_max)
        gmm = fit_joint_gmm(norm, self.n_components, self.reg * (1.0 / self.scale_) ** 2, self.random_state)
        self.mixture_ = LinearMixture.from_joint(gmm.weights_, gmm.means_, gmm.full_covariances_)
        self.attractor = data.target
        self.rho0_ = self.rho_margin * float(np.median(norms(data.xdot, axis=1)))
        self.settle_sigma_ = self.settle_radius * self.scale_
        arrival = self.scale_ * float(norms(self.mixture_(np.zeros((1, data.D)))[0]))
        self.settle_gain_ = max(arrival, self.rho0_) / self.settle_sigma_ if self.settle_sigma_ > 0 else 0.0
        self._mark_fitted()
        return self

    def _blended(self, z: np.ndarray) -> np.ndarray:
        """``f_hat`` blended into ``-k (x - x*)`` within ``sigma`` of the target (module
        docstring), in normalized units: ``z = (x - x*) / s``, velocities over ``s``."""
        f = self.mixture_(z)
        if self.settle_sigma_ <= 0:
            return f
        w = np.exp(-0.5 * (z * z).sum(1) / self.settle_radius**2)[:, None]
        return (1.0 - w) * f - (w * self.settle_gain_) * z

    def rho(self, x: np.ndarray) -> np.ndarray:
        """Minimal speed ``rho_v(|x - x*|)`` along ``-grad V`` (velocity units), shape (N,)."""
        r = norms(np.asarray(x, float) - self.attractor, axis=-1) / self.scale_
        return self.rho0_ * (1.0 - np.exp(-self.kappa0 * r))

    def unstable_velocity(self, x: np.ndarray) -> np.ndarray:
        """The field the correction acts on, (N, D): the GMR estimate ``f_hat(x)``, blended into
        ``-k (x - x*)`` within ``sigma`` of the target (the GMR itself beyond a few ``sigma``)."""
        arr, _ = self._states(x)
        return self.scale_ * self._blended((arr - self.attractor) / self.scale_)

    def _velocity(self, x: np.ndarray) -> np.ndarray:
        # the correction in normalized units z = (x - x*) / s, where grad_x V = grad_z V / s and
        # Vdot <= -rho |grad_x V| reads grad_z V . f_z <= -(rho / s) |grad_z V|
        z = (x - self.attractor) / self.scale_
        f = self._blended(z)
        _, g = self.lyapunov_.value_and_gradient(z)
        gg = (g * g).sum(1)
        viol = np.einsum("nd,nd->n", g, f) + self.rho(x) / self.scale_ * np.sqrt(gg)
        at_target = gg <= 1e-300
        coef = np.where(at_target, 0.0, np.maximum(viol, 0.0) / np.where(at_target, 1.0, gg))
        out = f - coef[:, None] * g
        out[at_target] = 0.0  # x = x*: the equilibrium
        return self.scale_ * out

    def _energy(self, x: np.ndarray) -> np.ndarray:
        return self.lyapunov_.value_and_gradient((x - self.attractor) / self.scale_)[0]
