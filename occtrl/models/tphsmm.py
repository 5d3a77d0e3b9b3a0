"""Task-parameterized HSMM: the HSMM whose emissions are frame-parameterized (section 4.1).

Each state k has one Gaussian per frame j, ``N(mu_kj, Sigma_kj)``, on the data seen from
that frame, ``z_j = A_j^-1 (x - b_j)`` (:class:`~occtrl.models.frames.Frames`); its emission
is ``log b_k(x) = sum_j log N(z_j | mu_kj, Sigma_kj)`` (as in TP-GMM). Training is the
explicit-duration EM of :class:`~occtrl.models.hsmm.HSMM` on the stacked frame-local data
``[z_1, ..., z_P]`` with these block emissions: durations and transitions are shared, only
the emission code changes. For new frames the frame Gaussians of every state are mapped to
the world and multiplied (:func:`~occtrl.models.frames.product_of_frames`), giving a
world-frame HSMM and a step-wise :class:`~occtrl.reference.Reference`, also for frames that
move over the horizon.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..exceptions import InputError
from ..reference import Reference
from .em import VARIANCE_FLOOR
from .frames import Frames, local_sequences, product_of_frames
from .gaussian import covariance_factors, estimate_covariances, log_gaussian, to_full
from .hsmm import HSMM, scaled_likelihoods, segment_forward, segment_forward_backward
from .init import kbins_labels, kmeans_plus_plus
from .markov_model import check_horizon, finite_init, pad_sequences
from .mixture import nearest


class TPHSMM(HSMM):
    """HSMM with task-parameterized emissions (P frames per state).

    Same arguments as :class:`HSMM`; ``reg`` is added to every frame covariance, in squared
    units of the frame-local data. ``init`` may be a dict with "means" (K, P, D) and
    optionally "covariances" (K, P, D, D for "full"), plus the HSMM entries.

    Fitted attributes: ``means_`` (K, P, D) and ``covariances_`` (native shape per frame with
    the frame axis after K: full (K, P, D, D), diag (K, P, D), spherical (K, P), tied
    (P, D, D)), and the HSMM's transitions and durations.
    """

    # ------------------------------------------------------------------ frame blocks
    @property
    def n_frames_(self) -> int:
        """Number of frames P."""
        self._check_fitted_or_fitting()
        return int(self.means_.shape[1])

    @property
    def n_features_(self) -> int:
        """Dimension D of the (world and frame-local) data."""
        self._check_fitted_or_fitting()
        return int(self.means_.shape[2])

    def _size(self) -> str:
        if not self._fitted:
            return ""
        return f"K={self.n_states}, P={self.n_frames_}, D={self.n_features_}, max_duration={self.max_duration_}"

    def _frame_cov(self, cov: np.ndarray, j: int) -> np.ndarray:
        return cov[j] if self.covariance_type == "tied" else cov[:, j]

    def _stack(self, blocks: list[np.ndarray]) -> np.ndarray:
        return np.stack(blocks, axis=0 if self.covariance_type == "tied" else 1)

    @property
    def full_covariances_(self) -> np.ndarray:
        """Frame-local covariances as full matrices, shape (K, P, D, D)."""
        K, P, D = self.means_.shape
        return np.stack([to_full(self._frame_cov(self.covariances_, j), self.covariance_type, K, D) for j in range(P)], axis=1)

    def _update_emissions(self, floor: float = 0.0) -> None:
        P = self.means_.shape[1]
        factors = [covariance_factors(self._frame_cov(self.covariances_, j), self.covariance_type, floor) for j in range(P)]
        self.covariances_ = self._stack([c for c, _ in factors])
        self._prec_chol = [u for _, u in factors]

    def _log_emissions(self, X: np.ndarray) -> np.ndarray:
        """``sum_j log N(z_j | mu_kj, Sigma_kj)`` for stacked local data X (N, P D): (N, K)."""
        K, P, D = self.means_.shape
        Z = X.reshape(X.shape[0], P, D)
        return sum(log_gaussian(Z[:, j], self.means_[:, j], self._prec_chol[j], self.covariance_type) for j in range(P))

    def _emission_mstep(self, X: np.ndarray, gamma: np.ndarray) -> None:
        K, P, D = self.means_.shape
        nk = gamma.sum(axis=0)
        empty = nk < 10 * np.finfo(float).eps
        nk_safe = np.where(empty, 1.0, nk)
        means = (gamma.T @ X / nk_safe[:, None]).reshape(K, P, D)
        means[empty] = self.means_[empty]
        Z = X.reshape(-1, P, D)
        cov = self._stack([estimate_covariances(Z[:, j], gamma, nk_safe, means[:, j], self.covariance_type, self._fit_reg) for j in range(P)])
        if empty.any() and self.covariance_type != "tied":
            cov[empty] = self.covariances_[empty]
        self.means_, self.covariances_ = means, cov
        self._update_emissions(VARIANCE_FLOOR)

    def _init_emissions(self, X: np.ndarray, lengths: list[int], rng: np.random.Generator) -> None:
        K = self.n_states
        P, D = self._PD
        N = X.shape[0]
        user = self.init if isinstance(self.init, dict) else {}
        if "means" in user:
            means = self._to_fit_means(finite_init(user["means"], "init['means']", (K, P, D)))
            labels = nearest(X, means.reshape(K, -1))
        elif self.init == "kmeans++":
            labels = nearest(X, np.asarray(kmeans_plus_plus(X, K, rng), dtype=float))
        else:  # k-bins (also the default for a dict without means)
            labels = kbins_labels(lengths, K)
        resp = np.zeros((N, K))
        resp[np.arange(N), labels] = 1.0
        if (resp.sum(0) < 2).any():  # a segment without data gets all the data (no NaN)
            resp[:, resp.sum(0) < 2] = 1.0 / N
        # one M-step from the hard assignment gives means and covariances of every frame
        self.means_ = np.zeros((K, P, D))
        self.covariances_ = self._stack([np.zeros((K, D, D))] * P)
        self._emission_mstep(X, resp)
        if "means" in user:
            self.means_ = means
            if "covariances" in user:
                self.covariances_ = self._to_fit_cov(finite_init(user["covariances"], "init['covariances']", self.covariances_.shape))
            self._update_emissions(VARIANCE_FLOOR)

    # ------------------------------------------------------------------ fit / inference
    def _stacked(self, demos: Any, frames: Sequence[Frames]) -> list[np.ndarray]:
        _, Zs = local_sequences(demos, frames, "TPHSMM")
        if self._fitted and Zs[0].shape[1:] != self.means_.shape[1:]:
            raise InputError(
                f"TPHSMM: data seen from P={Zs[0].shape[1]} frames with D={Zs[0].shape[2]}, but the model "
                f"has P={self.n_frames_}, D={self.n_features_}"
            )
        self._PD = Zs[0].shape[1:]
        return [z.reshape(z.shape[0], -1) for z in Zs]

    def fit(self, demos: Any, frames: Sequence[Frames]) -> TPHSMM:  # type: ignore[override]
        """Explicit-duration EM on the frame-local data.

        Args:
            demos: list of world-frame demonstrations (T_m, D).
            frames: one :class:`Frames` per demonstration (constant or with T_m steps).
        """
        _, Zs = local_sequences(demos, frames, "TPHSMM")  # validated before the model is touched
        self._PD = Zs[0].shape[1:]
        self._fit([z.reshape(z.shape[0], -1) for z in Zs])
        self._warn_cap()
        return self

    def score(self, demos: Any, frames: Sequence[Frames]) -> float:  # type: ignore[override]
        """Total log-likelihood of demonstrations seen from their frames."""
        return float(self._posteriors_local(self._stacked(demos, frames))[0].sum())

    def predict_proba(self, demo: np.ndarray, frames: Frames) -> np.ndarray:  # type: ignore[override]
        """State posteriors of one complete demonstration, shape (T, K)."""
        return self._posteriors_local(self._stacked([demo], [frames]))[1][0]

    def score_sequences(self, demos: Any, frames: Sequence[Frames]) -> np.ndarray:  # type: ignore[override]
        """Log-likelihood of each demonstration seen from its frames, shape (M,)."""
        return self._posteriors_local(self._stacked(demos, frames))[0]

    def predict(self, demo: np.ndarray, frames: Frames) -> np.ndarray:  # type: ignore[override]
        """Most probable state at each step of one demonstration (posterior argmax), (T,)."""
        return np.argmax(self.predict_proba(demo, frames), axis=1)

    def sample(self, T: int, random_state: Any = None, *, frames: Frames | None = None) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[override]
        """Draw one world-frame sequence for constant ``frames``: ``(X (T, D), states (T,))``."""
        if frames is None:
            raise InputError("TPHSMM.sample: give the frames")
        return self.world(frames).sample(T, self.random_state if random_state is None else random_state)

    def _posteriors_local(self, Zs: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        self._check_fitted()
        log_b, lengths = pad_sequences([len(z) for z in Zs], self._log_emissions(np.vstack(Zs)))
        ll, gamma, *_ = segment_forward_backward(log_b, lengths, self.startprob_, self.transmat_, self.duration_pmf_)
        return ll, gamma

    def activation(self, T: int, observations: np.ndarray | None = None, frames: Frames | None = None) -> np.ndarray:  # type: ignore[override]
        """Forward variable over a horizon (see :meth:`HSMM.activation`); partial
        ``observations`` (T_o, D) need the ``frames`` they were seen from."""
        if observations is None:
            return super().activation(T)
        if frames is None:
            raise InputError("TPHSMM.activation: observations need their frames")
        Z = self._stacked([observations], [frames])[0]
        return self._activation_local(T, Z)

    def _activation_local(self, T: int, Z: np.ndarray) -> np.ndarray:
        self._check_fitted()
        T = check_horizon(T)
        if len(Z) > T:
            raise InputError(f"observations: {len(Z)} samples for a horizon of T={T}")
        bt = np.ones((T, 1, self.n_states))
        bt[: len(Z), 0] = scaled_likelihoods(self._log_emissions(Z))
        return segment_forward(bt, self.startprob_, self._generation_transmat(), self.duration_pmf_)[2][:, 0]

    def forward_step(self, window: np.ndarray | None, x: np.ndarray | None, frames: Frames | None = None) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[override]
        """One online step (see :meth:`HSMM.forward_step`); an observation needs its
        (constant) ``frames``."""
        if x is None:
            return super().forward_step(window, None)
        if frames is None or not frames.constant:
            raise InputError("TPHSMM.forward_step: an observation needs its constant frames")
        z = self._stacked([np.atleast_2d(x)], [frames])[0][0]
        return self._forward_step_local(window, z)

    def _forward_step_local(self, window: np.ndarray | None, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        b = scaled_likelihoods(self._log_emissions(z[None])[0])
        W, q = super().forward_step(window, None)  # time step without emission...
        # ...then weigh the new segment mass by the emission and renormalize
        W, q = W * b, q * b
        z_ = q.sum() if q.sum() > 0 else 1.0
        return W / z_, q / z_

    # ------------------------------------------------------------------ world frame
    def world_params(self, frames: Frames) -> tuple[np.ndarray, np.ndarray]:
        """World-frame state Gaussians for new frames (product of the frame Gaussians):
        (K, D), (K, D, D) for constant frames, (T, K, D), (T, K, D, D) for frames over T steps."""
        self._check_fitted()
        if not isinstance(frames, Frames):
            raise InputError(f"frames must be a Frames, got {type(frames).__name__}")
        if (frames.P, frames.D) != self.means_.shape[1:]:
            raise InputError(f"frames have P={frames.P}, D={frames.D} but the model has P={self.n_frames_}, D={self.n_features_}")
        return product_of_frames(self.means_, self.full_covariances_, frames)

    def world(self, frames: Frames) -> HSMM:
        """The world-frame :class:`HSMM` for constant frames (shared durations/transitions)."""
        if not isinstance(frames, Frames) or not frames.constant:
            raise InputError("TPHSMM.world: needs constant Frames (use reference() for moving frames)")
        means, covs = self.world_params(frames)
        cfg = self._config()
        h = HSMM(**{**cfg, "covariance_type": "full"})
        h.means_, h.covariances_ = means, covs
        h.startprob_, h.transmat_ = self.startprob_.copy(), self.transmat_.copy()
        h.duration_mean_, h.duration_var_ = self.duration_mean_.copy(), self.duration_var_.copy()
        h.max_duration_ = self.max_duration_
        h.state_weights_ = self.state_weights_.copy()
        h.log_likelihood_history_, h.n_iter_, h.converged_ = list(self.log_likelihood_history_), self.n_iter_, self.converged_
        h.n_reseeded_ = self.n_reseeded_
        h._update_emissions()
        h._mark_fitted()
        return h

    def regress(  # type: ignore[override]
        self,
        x_in: Any,
        in_dims: Any,
        out_dims: Any = None,
        *,
        frames: Frames | None = None,
        priors: np.ndarray | None = None,
        multimodal: bool = False,
    ) -> Any:
        """GMR over the states in the world frame of constant ``frames`` (eq. 14-19)."""
        if frames is None:
            raise InputError("TPHSMM.regress: give the frames")
        return self.world(frames).regress(x_in, in_dims, out_dims, priors=priors, multimodal=multimodal)

    def reference(  # type: ignore[override]
        self,
        T: int | None = None,
        *,
        dt: float | None = None,
        frames: Frames | None = None,
        states: Any = None,
        method: str = "activation",
        random_state: Any = None,
    ) -> Reference:
        """World-frame step-wise Reference for new frames (Fig. 13 in moving frames).

        Args:
            T: horizon in steps (states from :meth:`HSMM.state_sequence` with ``method``).
            dt: time step in seconds stored on the Reference.
            frames: constant frames, or frames over exactly T steps (the product is then
                taken at every step, for the state active at that step).
            states: an explicit state sequence (T,) instead of ``T``.
        """
        if not isinstance(frames, Frames):
            raise InputError("TPHSMM.reference: give the frames of the new situation (frames=Frames(...))")
        self._check_fitted()
        states = self._reference_states(T, states, method, random_state)
        means, covs = self.world_params(frames)
        if frames.constant:
            mu, cov = means[states], covs[states]
        else:
            if frames.T != states.size:
                raise InputError(f"TPHSMM.reference: frames over {frames.T} steps for a horizon of T={states.size}")
            t = np.arange(states.size)
            mu, cov = means[t, states], covs[t, states]
        return Reference.from_covariances(mu, cov, reg=0.0, states=states, dt=dt)

    # ------------------------------------------------------------------ persistence
    def _set_state(self, state: dict[str, np.ndarray]) -> None:
        super()._set_state(state)
        self._PD = self.means_.shape[1:]
