"""Task-parameterized GMM (chapter sections 4.1 and 4.5).

Demonstrations are observed from P frames (:class:`~occtrl.models.frames.Frames`); every
datapoint is seen in each frame as ``z_j = A_j^-1 (x - b_j)``. EM fits one mixture on the
stacked frame-local data ``[z_1, ..., z_P]`` whose components are block-diagonal across
frames: component k has one Gaussian ``N(mu_kj, Sigma_kj)`` per frame and
``log p(z | k) = sum_j log N(z_j | mu_kj, Sigma_kj)``. For new frames the frame Gaussians are
mapped to the world and multiplied (:func:`~occtrl.models.frames.product_of_frames`), giving
a world-frame :class:`~occtrl.models.gmm.GMM` (and a :class:`~occtrl.reference.Reference`
by GMR over time, or along a state sequence).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .._validation import as_array, check_count, check_dims, check_real, check_states
from ..exceptions import InputError
from ..reference import DEFAULT_REG, Reference
from .em import VARIANCE_FLOOR, EMModel
from .frames import Frames, local_sequences, product_of_frames
from .gaussian import check_covariance_type, covariance_factors, estimate_covariances, gaussian_product, log_gaussian, to_full
from .gmm import GMM, normalized_log_prob, reference_queries, regression_dims
from .gmr import gmr
from .mixture import EMPTY_MASS, check_init, given_responsibilities, hard_responsibilities, init_config, initial_responsibilities, nearest, reseed


class TPGMM(EMModel):
    """Task-parameterized Gaussian mixture model.

    Args:
        n_components: number of components K (an integer >= 1).
        covariance_type: type of each frame block: ``"full"``, ``"diag"``, ``"spherical"``
            or ``"tied"`` (tied: one covariance per frame shared by the components).
        reg: added to the diagonal of every frame covariance at every M-step, in squared
            units of the frame-local data.
        init: ``"kbins"`` (each demonstration cut into K time segments, the usual choice
            for time-indexed skills), ``"kmeans++"``, ``"random"``, or a mapping with
            ``"means"`` (K, P, D) [, ``"weights"`` (K,), ``"covariances"`` (K, P, D, D)
            for ``full``] or ``"resp"`` (N, K).
        max_iter, tol: EM stopping, the rule of :mod:`occtrl.models.em`.
        random_state: seed or ``numpy.random.Generator`` (k-means++ and random init).
        verbose: progress line of the EM iterations on stderr.

    Attributes (after ``fit``):
        weights_: (K,); means_: frame-local means (K, P, D); covariances_: frame-local
        covariances in the native shape of the type with a frame axis after K (full:
        (K, P, D, D), diag: (K, P, D), spherical: (K, P), tied: (P, D, D));
        full_covariances_: (K, P, D, D); log_likelihood_history_, n_iter_, converged_,
        n_reseeded_ as for :class:`GMM`.
    """

    def __init__(
        self,
        n_components: int = 1,
        covariance_type: str = "full",
        reg: float = 1e-6,
        init: str | Mapping[str, Any] = "kbins",
        max_iter: int = 100,
        tol: float = 1e-6,
        random_state: int | np.random.Generator | None = None,
        verbose: bool = False,
    ) -> None:
        self.n_components = check_count(n_components, "n_components")
        self.covariance_type = check_covariance_type(covariance_type)
        self.reg = check_real(reg, "reg", unit="squared units of the frame-local data")
        self.init = check_init(init)
        if not isinstance(self.init, (str, Mapping)):
            raise InputError("init: give a method name or a mapping of parameters (means (K, P, D), ...)")
        self._set_em_settings(max_iter, tol, random_state, verbose)

    # ------------------------------------------------------------------ frame blocks
    def _frame_cov(self, cov: np.ndarray, j: int) -> np.ndarray:
        return cov[j] if self.covariance_type == "tied" else cov[:, j]

    def _stack(self, blocks: list[np.ndarray]) -> np.ndarray:
        return np.stack(blocks, axis=0 if self.covariance_type == "tied" else 1)

    def _set_params(self, weights: np.ndarray, means: np.ndarray, cov: np.ndarray, floor: float = 0.0) -> None:
        P = means.shape[1]
        factors = [covariance_factors(self._frame_cov(cov, j), self.covariance_type, floor) for j in range(P)]
        self.weights_, self.means_, self.covariances_ = weights, means, self._stack([c for c, _ in factors])
        self._prec_chol = [u for _, u in factors]

    def _log_prob(self, Z: np.ndarray) -> np.ndarray:
        """``log pi_k + sum_j log N(z_j | mu_kj, Sigma_kj)``, shape (N, K)."""
        lp = sum(log_gaussian(Z[:, j], self.means_[:, j], self._prec_chol[j], self.covariance_type) for j in range(Z.shape[1]))
        with np.errstate(divide="ignore"):
            return lp + np.log(self.weights_)[None]

    def _m_step(self, Z: np.ndarray, resp: np.ndarray, reg: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        N, P, D = Z.shape
        nk = resp.sum(axis=0) + 10 * np.finfo(float).eps
        means = (resp.T @ Z.reshape(N, P * D) / nk[:, None]).reshape(-1, P, D)
        cov = self._stack([estimate_covariances(Z[:, j], resp, nk, means[:, j], self.covariance_type, reg) for j in range(P)])
        return nk / nk.sum(), means, cov

    # ------------------------------------------------------------------ EM hooks
    def _em_n_components(self) -> int:
        return self.n_components

    def _em_initialize(self, Z: np.ndarray, lengths: list[int], rng: np.random.Generator) -> None:
        N, P, D = Z.shape
        K = self.n_components
        flat = Z.reshape(N, P * D)
        init = self.init
        if isinstance(init, str):
            resp = initial_responsibilities(flat, K, init, lengths, rng)
        elif "resp" in init:
            resp = given_responsibilities(init["resp"], N, K)
        else:
            means = as_array(init.get("means"), "init means")
            if means.shape != (K, P, D):
                raise InputError(f"init means: expected shape {(K, P, D)}, got {means.shape}")
            means = self._to_fit_means(means)
            w = as_array(init["weights"], "init weights") if "weights" in init else np.full(K, 1.0 / K)
            if w.shape != (K,) or (w < 0).any() or not w.sum() > 0:
                raise InputError(f"init weights: expected {K} non-negative values, got shape {w.shape}")
            if "covariances" in init:
                cov = self._to_fit_cov(as_array(init["covariances"], "init covariances"))
            else:  # nearest-mean partition in the stacked local space
                cov = self._m_step(Z, hard_responsibilities(nearest(flat, means.reshape(K, P * D)), K), self._fit_reg)[2]
            self._set_params(w / w.sum(), means, cov, floor=VARIANCE_FLOOR)
            return
        self._set_params(*self._m_step(Z, resp, self._fit_reg), floor=VARIANCE_FLOOR)

    def _em_e_step(self, Z: np.ndarray, lengths: list[int]) -> tuple[float, Any]:
        ll, resp = normalized_log_prob(self._log_prob(Z))
        return float(ll.sum()), (resp, ll)

    def _em_m_step(self, Z: np.ndarray, lengths: list[int], stats: Any) -> None:
        self._set_params(*self._m_step(Z, stats[0], self._fit_reg), floor=VARIANCE_FLOOR)

    def _em_reseed(self, Z: np.ndarray, lengths: list[int], stats: Any) -> int:
        """Move components with less than one sample of responsibility to the worst sample."""
        resp, ll = stats
        bad = np.flatnonzero(resp.sum(axis=0) < min(EMPTY_MASS, Z.shape[0] / self.n_components))
        if bad.size:
            params = reseed(self.weights_, self.means_, self.covariances_, Z, resp, ll, bad, self.covariance_type == "tied")
            self._set_params(*params, floor=VARIANCE_FLOOR)
        return int(bad.size)

    def _em_restore(self, center: np.ndarray, scale: float) -> None:
        self._set_params(self.weights_, self.means_ * scale + center, self.covariances_ * scale**2)

    # ------------------------------------------------------------------ fit
    def _local_data(self, demos: Any, frames: Sequence[Frames]) -> tuple[np.ndarray, list[int], np.ndarray]:
        seqs, local = local_sequences(demos, frames, "TPGMM")
        return np.concatenate(local), [s.shape[0] for s in seqs], np.vstack(seqs)

    def fit(self, demos: Any, frames: Sequence[Frames]) -> TPGMM:
        """Fit by EM on the frame-local data.

        Args:
            demos: list of world-frame demonstrations (T_m, D) (e.g. ``[t, x]`` from
                ``Demos.features(0, time=True)``).
            frames: one :class:`Frames` per demonstration (constant or with T_m steps).

        Returns:
            self.
        """
        Z, lengths, Xw = self._local_data(demos, frames)
        if Z.shape[0] < self.n_components:
            raise InputError(f"demos: {Z.shape[0]} samples for {self.n_components} components")
        self._run_em(Z, lengths, name="demos (frame-local)")
        self.data_min_, self.data_max_ = Xw.min(axis=0), Xw.max(axis=0)
        self._mark_fitted()
        return self

    # ------------------------------------------------------------------ evaluation
    def score(self, demos: Any, frames: Sequence[Frames]) -> float:
        """Total log-likelihood of demonstrations seen from their frames."""
        self._check_fitted()
        Z, _, _ = self._local_data(demos, frames)
        self._check_shape(Z.shape[1], Z.shape[2])
        return float(normalized_log_prob(self._log_prob(Z))[0].sum())

    def _check_shape(self, P: int, D: int) -> None:
        _, P0, D0 = self.means_.shape
        if (P, D) != (P0, D0):
            raise InputError(f"frames have P={P}, D={D} but the model was fitted with P={P0}, D={D0}")

    @property
    def full_covariances_(self) -> np.ndarray:
        """Frame-local covariances expanded to (K, P, D, D)."""
        self._check_fitted()
        K, P, D = self.means_.shape
        blocks = [to_full(self._frame_cov(self.covariances_, j), self.covariance_type, K, D) for j in range(P)]
        return np.stack(blocks, axis=1)

    def world_params(self, frames: Frames) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World-frame mixture for new frames (product of the frame Gaussians).

        Returns:
            ``(weights (K,), means, covariances)`` with means (K, D) and covariances
            (K, D, D) for constant frames, (T, K, D) and (T, K, D, D) for frames over T steps.
        """
        self._check_fitted()
        if not isinstance(frames, Frames):
            raise InputError(f"frames must be a Frames, got {type(frames).__name__}")
        self._check_shape(frames.P, frames.D)
        means, covs = product_of_frames(self.means_, self.full_covariances_, frames)
        return self.weights_.copy(), means, covs

    def world(self, frames: Frames, t: int | None = None) -> GMM:
        """The world-frame :class:`GMM` for constant frames (or time-varying ones at step ``t``).

        It has ``weights_``, ``means_``, ``covariances_`` (full) and can ``regress``,
        ``sample``, ``score`` and give a ``reference``.
        """
        if not frames.constant:
            if t is None:
                raise InputError(f"frames vary over {frames.T} steps: give the step t (or use reference())")
            frames = frames.at(t)
        w, means, covs = self.world_params(frames)
        return GMM.from_params(w, means, covs, "full", self.reg, data_range=(self.data_min_, self.data_max_))

    def regress(
        self,
        x_in: Any,
        in_dims: Sequence[int] | np.ndarray = (0,),
        out_dims: Sequence[int] | np.ndarray | None = None,
        *,
        frames: Frames | None = None,
        method: str = "product",
    ) -> tuple[np.ndarray, np.ndarray]:
        """GMR (eq. 14-19) in the world frame defined by ``frames``.

        Args:
            x_in: queries, shape (N, I) ((N,) when I = 1), in world coordinates.
            in_dims, out_dims: as for :meth:`GMM.regress`.
            frames: constant frames, or frames over N steps (query n then uses step n).
            method: ``"product"``: product of the frame Gaussians into a world mixture,
                then GMR (the chapter's order); ``"gmr"``: GMR in every frame on the
                frame-local inputs, then the product of the P conditional Gaussians per
                query (needs frames that do not mix input and output dimensions, e.g.
                ``Frames.from_poses(..., time=True)`` with time as input). The second is
                not affected by frames that disagree on the outputs shifting the
                components in time, and is usually closer on hand-overs between frames.

        Returns:
            ``(mean (N, O), cov (N, O, O))``.
        """
        if frames is None:
            raise InputError("TPGMM.regress: give the frames")
        self._check_fitted()
        i_dims, o_dims = regression_dims(in_dims, out_dims, self.means_.shape[2])
        if method == "product":
            w, means, covs = self.world_params(frames)
            return gmr(w, means, covs, x_in, i_dims, o_dims)
        if method != "gmr":
            raise InputError(f"method must be 'product' or 'gmr', got {method!r}")
        self._check_shape(frames.P, frames.D)
        x = as_array(x_in, "x_in")
        x = x[:, None] if x.ndim == 1 and i_dims.size == 1 else np.atleast_2d(x)
        if x.ndim != 2 or x.shape[1] != i_dims.size:
            raise InputError(f"x_in: expected (N, {i_dims.size}) for in_dims {i_dims.tolist()}, got shape {np.shape(x_in)}")
        if not frames.constant and frames.T != x.shape[0]:
            raise InputError(f"{x.shape[0]} queries for frames over {frames.T} steps")
        A, b, Ainv = frames.A, frames.b, frames._Ainv
        A_io = A[..., i_dims[:, None], o_dims]
        A_oi = A[..., o_dims[:, None], i_dims]
        if np.abs(A_io).max(initial=0.0) > 0 or np.abs(A_oi).max(initial=0.0) > 0:
            raise InputError("method='gmr' needs frames whose A does not mix in_dims and out_dims; use method='product'")
        full = self.full_covariances_
        Ainv_ii = Ainv[..., i_dims[:, None], i_dims]
        A_oo = A[..., o_dims[:, None], o_dims]
        mus, precs = [], []
        for j in range(frames.P):
            # frame-local inputs z_I = A_II^-1 (x_I - b_I), per query for moving frames
            z = np.einsum("...ij,...j->...i", Ainv_ii[..., j, :, :], x - b[..., j, i_dims])
            m, c = gmr(self.weights_, self.means_[:, j], full[:, j], z, i_dims, o_dims)
            Aj = A_oo[..., j, :, :]
            mus.append(np.einsum("...ij,...j->...i", Aj, m) + b[..., j, o_dims])
            Lc = np.linalg.cholesky(c)
            Linv = np.linalg.inv(Lc) @ np.linalg.inv(Aj)  # (A Sigma A^T)^-1 = (L^-1 A^-1)^T (L^-1 A^-1)
            precs.append(np.swapaxes(Linv, -1, -2) @ Linv)
        mean, cov, _ = gaussian_product(np.stack(mus, axis=1), np.stack(precs, axis=1))
        return mean, cov

    def reference(
        self,
        T: int | None = None,
        *,
        dt: float | None = None,
        frames: Frames | None = None,
        x_in: Any = None,
        states: Sequence[int] | np.ndarray | None = None,
        in_dims: Sequence[int] | np.ndarray = (0,),
        out_dims: Sequence[int] | np.ndarray | None = None,
        reg: float = DEFAULT_REG,
        method: str = "product",
    ) -> Reference:
        """A world-frame :class:`~occtrl.reference.Reference` for new frames.

        Either by GMR over the input dimension(s) (default: time, dimension 0) at ``T``
        steps spread over the training range (``T`` defaults to the steps of moving
        frames) or at the queries ``x_in``, or, given ``states`` (a state sequence, e.g.
        from an HSMM), the step-wise world Gaussians of those states (then ``out_dims``
        defaults to all dimensions).

        Args:
            T: number of steps.
            dt: time step in s stored on the Reference (default: the query spacing).
            frames: constant frames, or frames over T steps (then one query per step).
            x_in, in_dims, out_dims, method: see :meth:`regress`.
            states: a state sequence (T,) instead of GMR.
            reg: added to the covariances before inversion, squared units of the outputs.
        """
        self._check_fitted()
        if not isinstance(frames, Frames):
            raise InputError("TPGMM.reference: give the frames of the new situation (frames=Frames(...))")
        D = self.means_.shape[2]
        if states is not None:
            s = check_states(states, self.n_components, T=T)
            _, means, covs = self.world_params(frames)
            o = np.arange(D) if out_dims is None else check_dims(out_dims, D, "out_dims")
            if frames.constant:
                mu, cov = means[s], covs[s]
            else:
                if frames.T != s.size:
                    raise InputError(f"{s.size} states for frames over {frames.T} steps")
                mu, cov = means[np.arange(s.size), s], covs[np.arange(s.size), s]
            return Reference.from_covariances(mu[:, o], cov[:, o[:, None], o], reg=reg, states=s, dt=dt)
        if T is None and x_in is None and not frames.constant:
            T = frames.T
        i_dims = check_dims(in_dims, D, "in_dims")
        x_in, dt = reference_queries(T, dt, x_in, i_dims, self.data_min_, self.data_max_)
        mean, cov = self.regress(x_in, i_dims, out_dims, frames=frames, method=method)
        return Reference.from_covariances(mean, cov, reg=reg, dt=dt)

    # ------------------------------------------------------------------ Model hooks
    def _config(self) -> dict[str, Any]:
        return {
            "n_components": self.n_components,
            "covariance_type": self.covariance_type,
            "reg": self.reg,
            "init": init_config(self.init),
            **self._em_settings_config(),
        }

    def _size(self) -> str:
        K, P, D = self.means_.shape
        return f"K={K}, P={P} frames, D={D}"

    def _state(self) -> dict[str, np.ndarray]:
        return {
            "weights": self.weights_,
            "means": self.means_,
            "covariances": self.covariances_,
            "data_min": self.data_min_,
            "data_max": self.data_max_,
            **self._em_state(),
        }

    def _set_state(self, state: dict[str, np.ndarray]) -> None:
        self._set_params(state["weights"], state["means"], state["covariances"])
        self._set_em_state(state)
        self.data_min_, self.data_max_ = state["data_min"], state["data_max"]
