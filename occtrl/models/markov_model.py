"""Abstract base of the Markov-chain models with Gaussian emissions (HMM, HSMM, TP-HSMM).

What HMM and HSMM share lives here once: validation of lists of sequences (different
lengths, same dimension), padding for batched recursions, Gaussian emissions through
:mod:`occtrl.models.gaussian` (all four covariance types), their initialization and M-step,
topologies, GMR over the states (eq. 14-19 via :func:`occtrl.models.gmr.gmr`) and the
step-wise :class:`~occtrl.reference.Reference` of a state sequence (Fig. 13).

Regularization ``reg`` is added to the diagonal of every emission covariance, in squared
units of the data.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .._validation import as_array, check_count, check_finite, check_magnitude, check_real, check_states
from ..exceptions import InputError
from ..reference import Reference
from .em import VARIANCE_FLOOR, EMModel
from .gaussian import check_covariance_type, covariance_factors, estimate_covariances, log_gaussian, to_full
from .gmm import check_priors, regression_dims
from .gmr import ConditionalMixture, gmr
from .init import kbins_labels, kmeans_plus_plus
from .mixture import nearest
from .sequences import as_sequences

TOPOLOGIES = ("ergodic", "left-right", "periodic")
INITS = ("kbins", "kmeans++")


def check_topology(topology: str) -> str:
    """Raise unless ``topology`` is one of :data:`TOPOLOGIES`."""
    if topology not in TOPOLOGIES:
        raise InputError(f"topology must be one of {TOPOLOGIES}, got {topology!r}")
    return topology


def check_sequences(sequences: Any, name: str = "sequences", n_features: int | None = None) -> list[np.ndarray]:
    """Validated copies of a list of (T_m, D) sequences (see :func:`as_sequences`), with
    the dimension checked against a fitted model's ``n_features`` when given."""
    seqs = as_sequences(sequences, name=name)
    if n_features is not None and seqs[0].shape[1] != n_features:
        raise InputError(f"{name}: sequences have D={seqs[0].shape[1]} dimensions but the model was fitted on D={n_features}")
    if n_features is not None:  # queries of a fitted model: squared distances must stay finite
        for m, s in enumerate(seqs):
            check_magnitude(s, f"{name} sequence {m}")
    return seqs


def pad_sequences(lengths: Sequence[int] | np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Stack per-sample rows of concatenated sequences into a padded (M, T_max, ...) array.

    Args:
        lengths: T_m of the M sequences.
        values: per-sample values of all sequences concatenated, shape (sum T_m, ...).

    Returns:
        ``(padded, lengths)``: zeros after each sequence's end; lengths (M,) as an array.
    """
    lengths = np.asarray(lengths, dtype=int)
    if (lengths == lengths[0]).all():  # equal lengths: a reshape (a copy unless it is a view)
        out = values.reshape((len(lengths), lengths[0]) + values.shape[1:])
        return (out.copy() if np.may_share_memory(out, values) else out), lengths
    out = np.zeros((len(lengths), lengths.max()) + values.shape[1:])
    mask = np.arange(lengths.max())[None] < lengths[:, None]
    out[mask] = values
    return out, lengths


def unpad(padded: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """The inverse of :func:`pad_sequences`: rows (sum T_m, ...) in sequence order."""
    if (lengths == lengths[0]).all():
        return padded.reshape((-1,) + padded.shape[2:])
    return padded[np.arange(padded.shape[1])[None] < lengths[:, None]]


class MarkovModel(EMModel):
    """Shared machinery of Markov models with one Gaussian per state.

    Fitted attributes (set by the subclasses' ``fit``): ``means_`` (K, D),
    ``covariances_`` (native shape of ``covariance_type``), ``startprob_`` (K,),
    ``transmat_`` (K, K), ``state_weights_`` (K,) (average state occupancy over the training
    data, the GMR priors), ``log_likelihood_history_`` (total log-likelihood of the training
    data after 0, 1, ..., ``n_iter_`` EM iterations; entry 0 is the initialization, as for
    :class:`GMM`), ``n_iter_`` (M-steps run), ``converged_``. EM follows the loop and
    stopping rule of :mod:`occtrl.models.em`.
    """

    def __init__(
        self,
        n_states: int,
        covariance_type: str = "full",
        topology: str = "ergodic",
        reg: float = 1e-6,
        init: str | dict[str, Any] = "kbins",
        max_iter: int = 100,
        tol: float = 1e-6,
        random_state: int | np.random.Generator | None = None,
        verbose: bool = False,
    ) -> None:
        self.n_states = check_count(n_states, "n_states")
        self.covariance_type = check_covariance_type(covariance_type)
        self.topology = check_topology(topology)
        self.reg = check_real(reg, "reg", unit="squared data units")
        if not isinstance(init, dict) and init not in INITS:
            raise InputError(f"init must be one of {INITS} or a dict of initial parameters, got {init!r}")
        self.init = init
        self._set_em_settings(max_iter, tol, random_state, verbose)

    # ------------------------------------------------------------------ persistence hooks
    def _config(self) -> dict[str, Any]:
        return {
            "n_states": self.n_states,
            "covariance_type": self.covariance_type,
            "topology": self.topology,
            "reg": self.reg,
            "init": self.init if isinstance(self.init, str) else "kbins",
            **self._em_settings_config(),
        }

    def _state(self) -> dict[str, np.ndarray]:
        return {
            "means": self.means_,
            "covariances": self.covariances_,
            "startprob": self.startprob_,
            "transmat": self.transmat_,
            "state_weights": self.state_weights_,
            **self._em_state(),
        }

    def _set_state(self, state: dict[str, np.ndarray]) -> None:
        self.means_ = np.array(state["means"], dtype=float)
        self.covariances_ = np.array(state["covariances"], dtype=float)
        self.startprob_ = np.array(state["startprob"], dtype=float)
        self.transmat_ = np.array(state["transmat"], dtype=float)
        self.state_weights_ = np.array(state["state_weights"], dtype=float)
        self._set_em_state(state)
        self._update_emissions()

    def _size(self) -> str:
        return f"K={self.n_states}, D={self.n_features_}" if self._fitted else ""

    # ------------------------------------------------------------------ emissions
    @property
    def n_features_(self) -> int:
        """Dimension D of the observations."""
        self._check_fitted_or_fitting()
        return int(self.means_.shape[1])

    def _check_fitted_or_fitting(self) -> None:
        if not hasattr(self, "means_"):
            self._check_fitted()

    def _update_emissions(self, floor: float = 0.0) -> None:
        """Precision factors of the emissions; during a fit, ``floor`` keeps the
        covariances positive definite (:data:`~occtrl.models.em.VARIANCE_FLOOR`)."""
        self.covariances_, self._prec_chol = covariance_factors(self.covariances_, self.covariance_type, floor)

    def _log_emissions(self, X: np.ndarray) -> np.ndarray:
        """``log N(x_n | mu_k, Sigma_k)``, shape (N, K)."""
        return log_gaussian(X, self.means_, self._prec_chol, self.covariance_type)

    def _emission_mstep(self, X: np.ndarray, gamma: np.ndarray) -> None:
        """Weighted means and covariances from state posteriors ``gamma`` (N, K)."""
        nk = np.ones(gamma.shape[0]) @ gamma
        # a state that received no data keeps its emission (no NaN); its weight is ~0
        empty = nk < 10 * np.finfo(float).eps
        nk_safe = np.where(empty, 1.0, nk)
        means = (gamma.T @ X) / nk_safe[:, None]
        means[empty] = self.means_[empty]
        cov = estimate_covariances(X, gamma, nk_safe, means, self.covariance_type, self._fit_reg)
        if empty.any() and self.covariance_type != "tied":
            cov[empty] = self.covariances_[empty]
        self.means_, self.covariances_ = means, cov
        self._update_emissions(VARIANCE_FLOOR)

    @property
    def full_covariances_(self) -> np.ndarray:
        """Emission covariances as full matrices, shape (K, D, D)."""
        self._check_fitted_or_fitting()
        return to_full(self.covariances_, self.covariance_type, self.n_states, self.means_.shape[1])

    # ------------------------------------------------------------------ initialization
    def _init_emissions(self, X: np.ndarray, lengths: list[int], rng: np.random.Generator) -> None:
        """Initial means/covariances (normalized units of the fit): k-bins (each sequence
        cut into K equal segments), k-means++ on the stacked samples, or the user's dict."""
        K, D = self.n_states, X.shape[1]
        if isinstance(self.init, dict) and "means" in self.init:
            means = self._to_fit_means(finite_init(self.init["means"], "init['means']", (K, D)))
            cov_shape = {"full": (K, D, D), "diag": (K, D), "spherical": (K,), "tied": (D, D)}[self.covariance_type]
            if "covariances" in self.init:
                cov = self._to_fit_cov(finite_init(self.init["covariances"], "init['covariances']", cov_shape))
            else:  # hard assignment to the given means
                cov = self._hard_covariances(X, nearest(X, means), means)
            self.means_, self.covariances_ = means, cov
            self._update_emissions(VARIANCE_FLOOR)
            return
        if self.init == "kbins" or isinstance(self.init, dict):
            labels = kbins_labels(lengths, K)
            means = np.array([X[labels == k].mean(0) for k in range(K)])
        else:
            means = np.asarray(kmeans_plus_plus(X, K, rng), dtype=float)
            labels = nearest(X, means)
        self.means_ = means
        self.covariances_ = self._hard_covariances(X, labels, means)
        self._update_emissions(VARIANCE_FLOOR)

    def _hard_covariances(self, X: np.ndarray, labels: np.ndarray, means: np.ndarray) -> np.ndarray:
        resp = np.zeros((X.shape[0], self.n_states))
        resp[np.arange(X.shape[0]), labels] = 1.0
        # a component with fewer than two samples gets the data's covariance (no NaN)
        nk = resp.sum(0)
        few = nk < 2
        if few.any():
            resp[:, few] = 1.0 / X.shape[0]
            nk = resp.sum(0)
        return estimate_covariances(X, resp, nk, means, self.covariance_type, self._fit_reg)

    # ------------------------------------------------------------------ topology
    def _transition_mask(self) -> np.ndarray:
        """Allowed transitions (K, K) of the topology (self-transitions included)."""
        K = self.n_states
        if self.topology == "ergodic":
            return np.ones((K, K), dtype=bool)
        mask = np.eye(K, dtype=bool) | np.eye(K, k=1, dtype=bool)
        if self.topology == "periodic":
            mask[K - 1, 0] = True
        return mask

    def _start_mask(self) -> np.ndarray:
        mask = np.ones(self.n_states, dtype=bool)
        if self.topology == "left-right":
            mask[1:] = False
        return mask

    def _check_lengths(self, lengths: Sequence[int], name: str) -> None:
        if self.topology == "left-right":
            for m, n in enumerate(lengths):
                if n < self.n_states:
                    raise InputError(
                        f"{name} sequence {m}: {n} samples is shorter than the {self.n_states} states of the "
                        "left-right model (every state must be visited)"
                    )

    # ------------------------------------------------------------------ EM driver
    def _em_n_components(self) -> int:
        return self.n_states

    def _em_restore(self, center: np.ndarray, scale: float) -> None:
        self.means_ = self.means_ * scale + center.reshape(self.means_.shape[1:])
        self.covariances_ = self.covariances_ * scale**2
        self._update_emissions()

    def _fit(self, sequences: Any, name: str = "sequences") -> None:
        """EM on validated sequences; ``_em_e_step`` returns stats ``(gamma, ..., lengths)``."""
        seqs = check_sequences(sequences, f"{type(self).__name__}.fit")
        lengths = [len(s) for s in seqs]
        self._check_lengths(lengths, f"{type(self).__name__}.fit")
        for attr in ("means_",):  # a refit starts from scratch
            if hasattr(self, attr):
                delattr(self, attr)
        self._fitted = False
        stats = self._run_em(np.vstack(seqs), lengths, name=name)
        # GMR priors: average occupancy under the final parameters (stats = (gamma, ..., lengths))
        gamma, padded_lengths = stats[0], stats[-1]
        g = gamma[np.arange(gamma.shape[1])[None] < padded_lengths[:, None]].sum(0)
        self.state_weights_ = g / g.sum()
        self._mark_fitted()

    # ------------------------------------------------------------------ GMR over states
    def regress(
        self,
        x_in: Any,
        in_dims: Sequence[int] | np.ndarray,
        out_dims: Sequence[int] | np.ndarray | None = None,
        *,
        priors: np.ndarray | None = None,
        multimodal: bool = False,
    ) -> tuple[np.ndarray, np.ndarray] | tuple[np.ndarray, np.ndarray, ConditionalMixture]:
        """GMR over the states (eq. 14-19): ``p(x_O | x_I)`` with the states as components.

        The same signature as :meth:`occtrl.models.GMM.regress`.

        Args:
            x_in: queries, shape (N, I) (see :func:`occtrl.models.gmr.gmr`).
            in_dims, out_dims: dimension indices (changeable at every call); the outputs
                default to every other dimension.
            priors: state weights (K,), or one row per query (N, K); default
                ``state_weights_`` (average occupancy). Pass e.g. :meth:`HSMM.activation`
                rows for time-driven weights (Fig. 12).
            multimodal: also return the conditional mixture.

        Returns:
            mean (N, O), covariance (N, O, O) [, ConditionalMixture].
        """
        self._check_fitted()
        i_dims, o_dims = regression_dims(in_dims, out_dims, self.n_features_)
        w = self.state_weights_ if priors is None else check_priors(priors, self.n_states)
        return gmr(w, self.means_, self.full_covariances_, x_in, i_dims, o_dims, multimodal)

    # ------------------------------------------------------------------ references
    def reference(
        self,
        T: int | None = None,
        *,
        dt: float | None = None,
        states: Sequence[int] | np.ndarray | None = None,
        method: str = "activation",
        random_state: Any = None,
    ) -> Reference:
        """Step-wise :class:`~occtrl.reference.Reference` of a state sequence (Fig. 13):
        ``mu_t = mu_{s_t}``, ``Q_t = Sigma_{s_t}^{-1}``, covariances and ``states`` set.

        Args:
            T: horizon in steps (the model's time step: durations are in steps); the
                states then come from ``state_sequence(T, method, random_state)``.
            dt: time step in seconds stored on the Reference.
            states: an explicit state sequence (T,) instead, e.g. ``decode(demo)[0]``
                (``T``, if given, must match).
            method, random_state: see ``state_sequence``.
        """
        self._check_fitted()
        return self._states_reference(self._reference_states(T, states, method, random_state), dt)

    def _reference_states(self, T: Any, states: Any, method: str, random_state: Any) -> np.ndarray:
        """The state sequence of ``reference``: the given one (of T steps when T is given)
        or one generated for T steps."""
        if states is not None:
            return check_states(states, self.n_states, T=T)
        if T is None:
            raise InputError("reference: give T (steps) or states")
        return self.state_sequence(T, method, random_state)

    def _states_reference(self, s: np.ndarray, dt: float | None) -> Reference:
        cov = self.full_covariances_
        # the covariances already carry reg; their precisions are exact Cholesky inverses
        U = self._prec_chol_full()
        prec = U @ np.swapaxes(U, 1, 2)  # P = U U^T
        return Reference(self.means_[s], prec[s], cov=cov[s], states=s, dt=dt)

    def _prec_chol_full(self) -> np.ndarray:
        """Upper Cholesky factors of the precisions as (K, D, D) matrices."""
        K, D = self.n_states, self.means_.shape[1]
        pc = self._prec_chol
        if self.covariance_type == "full":
            return pc
        if self.covariance_type == "tied":
            return np.broadcast_to(pc, (K, D, D)).copy()
        if self.covariance_type == "diag":
            return np.einsum("kd,de->kde", pc, np.eye(D))
        return pc[:, None, None] * np.eye(D)[None]

    # ------------------------------------------------------------------ sampling helper
    def _sample_emissions(self, states: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        L = np.linalg.cholesky(self.full_covariances_)
        z = rng.standard_normal((states.size, self.means_.shape[1]))
        return self.means_[states] + np.einsum("tij,tj->ti", L[states], z)


def check_horizon(T: Any) -> int:
    """A horizon in steps: a positive integer."""
    return check_count(T, "T (steps)")


def finite_init(value: Any, name: str, shape: tuple[int, ...]) -> np.ndarray:
    """A user-given initial parameter: finite and of the expected shape."""
    arr = as_array(value, name)
    if arr.shape != shape:
        raise InputError(f"{name}: expected shape {shape}, got {arr.shape}")
    check_finite(arr.reshape(-1, 1) if arr.ndim == 0 else arr, name)
    return arr
