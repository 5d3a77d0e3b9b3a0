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

import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .._validation import as_array, check_dims
from ..exceptions import ConvergenceWarning, DegenerateDataWarning, InputError
from ..progress import Progress, stage
from ..reference import DEFAULT_REG, Reference
from .base import Model
from .frames import Frames, local_sequences, product_of_frames
from .gaussian import estimate_covariances, gaussian_product, log_gaussian, precision_cholesky, to_full
from .gmm import EMPTY_MASS, GMM, set_em_settings
from .gmr import gmr
from .init import as_rng, kbins_labels, kmeans_plus_plus


class TPGMM(Model):
    """Task-parameterized Gaussian mixture model.

    Args:
        n_components: number of components K.
        covariance_type: type of each frame block: ``"full"``, ``"diag"``, ``"spherical"``
            or ``"tied"`` (tied: one covariance per frame shared by the components).
        reg: added to the diagonal of every frame covariance at every M-step, in squared
            units of the frame-local data.
        init: ``"kbins"`` (each demonstration cut into K time segments, the usual choice
            for time-indexed skills), ``"kmeans++"``, ``"random"``, or a mapping with
            ``"means"`` (K, P, D) [, ``"weights"`` (K,), ``"covariances"`` (K, P, D, D)
            for ``full``] or ``"resp"`` (N, K).
        max_iter, tol: EM stops after ``max_iter`` M-steps or when the total
            log-likelihood changes by less than ``tol`` times its magnitude.
        random_state: seed or ``numpy.random.Generator`` (k-means++ and random init).
        verbose: progress line of the EM iterations on stderr.

    Attributes (after ``fit``):
        weights_: (K,); means_: frame-local means (K, P, D); covariances_: frame-local
        covariances in the native shape of the type with a frame axis after K (full:
        (K, P, D, D), diag: (K, P, D), spherical: (K, P), tied: (P, D, D));
        log_likelihood_history_, n_iter_, converged_ as for :class:`GMM`.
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
        set_em_settings(self, n_components, covariance_type, reg, init, max_iter, tol, random_state, verbose)

    # ------------------------------------------------------------------ frame blocks
    def _frame_cov(self, cov: np.ndarray, j: int) -> np.ndarray:
        return cov[j] if self.covariance_type == "tied" else cov[:, j]

    def _stack(self, blocks: list[np.ndarray]) -> np.ndarray:
        return np.stack(blocks, axis=0 if self.covariance_type == "tied" else 1)

    def _set_params(self, weights: np.ndarray, means: np.ndarray, cov: np.ndarray) -> None:
        self.weights_, self.means_, self.covariances_ = weights, means, cov
        P = means.shape[1]
        self._prec_chol = [precision_cholesky(self._frame_cov(cov, j), self.covariance_type) for j in range(P)]

    def _log_prob(self, Z: np.ndarray) -> np.ndarray:
        """``log pi_k + sum_j log N(z_j | mu_kj, Sigma_kj)``, shape (N, K)."""
        lp = sum(
            log_gaussian(Z[:, j], self.means_[:, j], self._prec_chol[j], self.covariance_type)
            for j in range(Z.shape[1])
        )
        with np.errstate(divide="ignore"):
            return lp + np.log(self.weights_)[None]

    def _e_step(self, Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lp = self._log_prob(Z)
        m = lp.max(axis=1, keepdims=True)
        e = np.exp(lp - m)
        s = e.sum(axis=1, keepdims=True)
        return (np.log(s) + m)[:, 0], e / s

    def _m_step(self, Z: np.ndarray, resp: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        N, P, D = Z.shape
        nk = resp.sum(axis=0) + 10 * np.finfo(float).eps
        means = (resp.T @ Z.reshape(N, P * D) / nk[:, None]).reshape(-1, P, D)
        cov = self._stack(
            [estimate_covariances(Z[:, j], resp, nk, means[:, j], self.covariance_type, self.reg) for j in range(P)]
        )
        return nk / nk.sum(), means, cov

    def _initialize(self, Z: np.ndarray, lengths: list[int], rng: np.random.Generator) -> None:
        N, P, D = Z.shape
        K = self.n_components
        flat = Z.reshape(N, P * D)
        init = self.init
        if isinstance(init, str):
            if init == "kbins":
                labels = kbins_labels(lengths, K)
            elif init == "kmeans++":
                c = kmeans_plus_plus(flat, K, rng)
                labels = np.argmin((flat * flat).sum(1)[:, None] - 2 * flat @ c.T + (c * c).sum(1)[None], axis=1)
            else:
                resp = rng.uniform(size=(N, K))
                self._set_params(*self._m_step(Z, resp / resp.sum(1, keepdims=True)))
                return
            resp = np.zeros((N, K))
            resp[np.arange(N), labels] = 1.0
            self._set_params(*self._m_step(Z, resp))
            return
        unknown = set(init) - {"means", "weights", "covariances", "resp"}
        if unknown:
            raise InputError(f"init: unknown keys {sorted(unknown)} (means, weights, covariances or resp)")
        if "resp" in init:
            resp = as_array(init["resp"], "init resp", ndim=2)
            if resp.shape != (N, K) or (resp < 0).any() or not (resp.sum(1) > 0).all():
                raise InputError(f"init resp: expected non-negative (N, K) = {(N, K)} with positive rows, got {resp.shape}")
            self._set_params(*self._m_step(Z, resp / resp.sum(1, keepdims=True)))
            return
        means = as_array(init.get("means"), "init means")
        if means.shape != (K, P, D):
            raise InputError(f"init means: expected shape {(K, P, D)}, got {means.shape}")
        w = as_array(init["weights"], "init weights") if "weights" in init else np.full(K, 1.0 / K)
        if w.shape != (K,) or (w < 0).any() or w.sum() <= 0:
            raise InputError(f"init weights: expected {K} non-negative values, got shape {w.shape}")
        if "covariances" in init:
            cov = as_array(init["covariances"], "init covariances")
        else:  # nearest-mean partition in the stacked local space
            c = means.reshape(K, P * D)
            labels = np.argmin((flat * flat).sum(1)[:, None] - 2 * flat @ c.T + (c * c).sum(1)[None], axis=1)
            resp = np.zeros((N, K))
            resp[np.arange(N), labels] = 1.0
            cov = self._m_step(Z, resp)[2]
        self._set_params(w / w.sum(), means, cov)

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
        N, P, D = Z.shape
        K = self.n_components
        if N < K:
            raise InputError(f"demos: {N} samples for {K} components")
        rng = as_rng(self.random_state)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", DegenerateDataWarning)
            self._initialize(Z, lengths, rng)
            history: list[float] = []
            self.converged_ = False
            self.n_reseeded_ = 0
            it = 0
            bar = Progress(range(self.max_iter + 1), "TP-GMM EM", enabled=self.verbose)
            for it in bar:
                ll, resp = self._e_step(Z)
                history.append(float(ll.sum()))
                bar.info = f"log-lik {history[-1]:.6g}"
                if it > 0 and abs(history[-1] - history[-2]) <= self.tol * abs(history[-2]):
                    self.converged_ = True
                    break
                if it == self.max_iter:
                    break
                self._set_params(*self._m_step(Z, resp))
                self._reseed_empty(Z, resp, ll)
        degenerate = sorted({str(w.message) for w in caught if issubclass(w.category, DegenerateDataWarning)})
        for w in caught:
            if not issubclass(w.category, DegenerateDataWarning):
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        if degenerate or self.n_reseeded_:
            extra = [f"{self.n_reseeded_} empty component(s) re-seeded"] if self.n_reseeded_ else []
            warnings.warn("TPGMM.fit: degenerate data: " + "; ".join(degenerate + extra), DegenerateDataWarning, stacklevel=2)
        if not self.converged_ and self.max_iter > 0 and self.tol > 0:
            warnings.warn(f"TPGMM.fit: not converged after {self.max_iter} iterations", ConvergenceWarning, stacklevel=2)
        self.n_iter_ = it
        self.log_likelihood_history_ = history
        stage(
            f"TPGMM.fit: {it} iterations, log-likelihood {history[-1]:.6g}"
            + (" (converged)" if self.converged_ else ""),
            enabled=self.verbose,
        )
        self.data_min_, self.data_max_ = Xw.min(axis=0), Xw.max(axis=0)
        self._mark_fitted()
        return self

    def _reseed_empty(self, Z: np.ndarray, resp: np.ndarray, ll: np.ndarray) -> None:
        """Move components with less than one sample of responsibility to the worst sample."""
        nk = resp.sum(axis=0)
        bad = np.flatnonzero(nk < min(EMPTY_MASS, Z.shape[0] / self.n_components))
        if bad.size == 0 or self.n_reseeded_ >= 2 * self.n_components:
            return
        order = np.argsort(ll)
        w, means, cov = self.weights_.copy(), self.means_.copy(), self.covariances_.copy()
        for i, k in enumerate(bad):
            n = order[i % order.size]
            donor = int(np.argmax(np.where(np.arange(w.size) == k, -np.inf, resp[n])))
            means[k] = Z[n]
            if self.covariance_type != "tied":
                cov[k] = cov[donor]
            w[k] = w[donor] = 0.5 * (w[k] + w[donor])
        self._set_params(w / w.sum(), means, cov)
        self.n_reseeded_ += int(bad.size)

    # ------------------------------------------------------------------ evaluation
    def score(self, demos: Any, frames: Sequence[Frames]) -> float:
        """Total log-likelihood of demonstrations seen from their frames."""
        self._check_fitted()
        Z, _, _ = self._local_data(demos, frames)
        self._check_shape(Z.shape[1], Z.shape[2])
        return float(self._e_step(Z)[0].sum())

    def _check_shape(self, P: int, D: int) -> None:
        _, P0, D0 = self.means_.shape
        if (P, D) != (P0, D0):
            raise InputError(f"frames have P={P}, D={D} but the model was fitted with P={P0}, D={D0}")

    @property
    def full_covariances(self) -> np.ndarray:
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
        means, covs = product_of_frames(self.means_, self.full_covariances, frames)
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
        frames: Frames,
        x_in: Any,
        in_dims: Sequence[int] | np.ndarray = (0,),
        out_dims: Sequence[int] | np.ndarray | None = None,
        method: str = "product",
    ) -> tuple[np.ndarray, np.ndarray]:
        """GMR (eq. 14-19) in the world frame defined by ``frames``.

        Args:
            frames: constant frames, or frames over N steps (query n then uses step n).
            x_in: queries, shape (N, I) ((N,) when I = 1), in world coordinates.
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
        self._check_fitted()
        D = self.means_.shape[2]
        i_dims = check_dims(in_dims, D, "in_dims")
        o_dims = np.setdiff1d(np.arange(D), i_dims) if out_dims is None else check_dims(out_dims, D, "out_dims")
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
        full = self.full_covariances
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
        frames: Frames,
        x_in: Any = None,
        T: int | None = None,
        in_dims: Sequence[int] | np.ndarray = (0,),
        out_dims: Sequence[int] | np.ndarray | None = None,
        states: Sequence[int] | np.ndarray | None = None,
        reg: float = DEFAULT_REG,
        dt: float | None = None,
        method: str = "product",
    ) -> Reference:
        """A world-frame :class:`~occtrl.reference.Reference` for new frames.

        Either by GMR over the input dimension(s) (default: time, dimension 0) at queries
        ``x_in`` or at ``T`` steps spread over the training range, or, given ``states``
        (a state sequence, e.g. from an HSMM), the step-wise world Gaussians of those states
        (then ``out_dims`` defaults to all dimensions).

        Args:
            frames: constant frames, or frames over T steps (then one query per step).
            method: ``"product"`` or ``"gmr"``, see :meth:`regress`.
            reg: added to the covariances before inversion, squared units of the outputs.
        """
        self._check_fitted()
        D = self.means_.shape[2]
        if states is not None:
            s = np.asarray(states)
            if s.ndim != 1 or s.dtype.kind not in "iu" or (s < 0).any() or (s >= self.n_components).any():
                raise InputError(f"states must be integers in [0, {self.n_components}), got {states!r}")
            _, means, covs = self.world_params(frames)
            o = np.arange(D) if out_dims is None else check_dims(out_dims, D, "out_dims")
            steps = np.arange(s.size)
            if frames.constant:
                mu, cov = means[s], covs[s]
            else:
                if frames.T != s.size:
                    raise InputError(f"{s.size} states for frames over {frames.T} steps")
                mu, cov = means[steps, s], covs[steps, s]
            return Reference.from_covariances(mu[:, o], cov[:, o[:, None], o], reg=reg, states=s, dt=dt)
        i_dims = check_dims(in_dims, D, "in_dims")
        if (x_in is None) == (T is None):
            if x_in is None and not frames.constant:
                T = frames.T
            else:
                raise InputError("reference: give exactly one of x_in or T")
        if x_in is None:
            if i_dims.size != 1:
                raise InputError("reference(T=...) needs a single input dimension; give x_in otherwise")
            lo, hi = self.data_min_[i_dims[0]], self.data_max_[i_dims[0]]
            x_in = np.linspace(lo, hi, int(T))
            if dt is None and int(T) > 1 and hi > lo:
                dt = float((hi - lo) / (int(T) - 1))
        mean, cov = self.regress(frames, x_in, i_dims, out_dims, method)
        return Reference.from_covariances(mean, cov, reg=reg, dt=dt)

    # ------------------------------------------------------------------ Model hooks
    def _config(self) -> dict[str, Any]:
        init: Any = self.init
        if not isinstance(init, str):
            init = {k: np.asarray(v, dtype=float).tolist() for k, v in init.items()}
        rs = self.random_state if isinstance(self.random_state, (int, type(None))) else None
        return {
            "n_components": self.n_components,
            "covariance_type": self.covariance_type,
            "reg": self.reg,
            "init": init,
            "max_iter": self.max_iter,
            "tol": self.tol,
            "random_state": rs,
            "verbose": self.verbose,
        }

    def __repr__(self) -> str:
        cfg = self._config()
        if not isinstance(cfg["init"], str):
            cfg["init"] = "<given>"
        args = ", ".join(f"{k}={v!r}" for k, v in cfg.items())
        return f"TPGMM({args}) [{self._size() if self._fitted else 'not fitted'}]"

    def _size(self) -> str:
        K, P, D = self.means_.shape
        return f"K={K}, P={P} frames, D={D}"

    def _state(self) -> dict[str, np.ndarray]:
        return {
            "weights": self.weights_,
            "means": self.means_,
            "covariances": self.covariances_,
            "log_likelihood_history": np.asarray(self.log_likelihood_history_, dtype=float),
            "n_iter": np.array(self.n_iter_),
            "converged": np.array(self.converged_),
            "n_reseeded": np.array(self.n_reseeded_),
            "data_min": self.data_min_,
            "data_max": self.data_max_,
        }

    def _set_state(self, state: dict[str, np.ndarray]) -> None:
        self._set_params(state["weights"], state["means"], state["covariances"])
        self.log_likelihood_history_ = state["log_likelihood_history"].tolist()
        self.n_iter_ = int(state["n_iter"])
        self.converged_ = bool(state["converged"])
        self.n_reseeded_ = int(state["n_reseeded"])
        self.data_min_, self.data_max_ = state["data_min"], state["data_max"]
