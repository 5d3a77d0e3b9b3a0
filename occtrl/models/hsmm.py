"""Hidden semi-Markov model: explicit state durations (chapter section 3.7.3, eq. 43-44).

The HMM's implicit geometric duration (eq. 43) is replaced by an explicit duration
distribution per state, Gaussian or lognormal, discretized on ``1..max_duration`` steps.
Training is a true explicit-duration EM: forward-backward over *segments* (state, start,
duration) (:mod:`occtrl.models.segments`, the functional core), not durations counted from
Viterbi paths.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from scipy.special import ndtr, ndtri

from .._validation import check_count, check_real
from ..exceptions import DegenerateDataWarning, InputError
from .init import as_rng
from .markov_model import MarkovModel, check_horizon, check_sequences, finite_init, pad_sequences, unpad
from .segments import EMISSION_FLOOR, PMF_CUTOFF, duration_pmf, scaled_likelihoods, segment_forward, segment_forward_backward

__all__ = ["EMISSION_FLOOR", "PMF_CUTOFF", "HSMM", "duration_pmf", "scaled_likelihoods", "segment_forward", "segment_forward_backward"]

DURATIONS = ("gaussian", "lognormal")
#: ``max_duration=None``: durations are capped at this quantile of the broadest state's
#: duration distribution, chosen again before every E-step (see :meth:`HSMM.duration_cap`);
#: each state's own tails below ``1 - CAP_QUANTILE`` are cut too (per-state caps).
CAP_QUANTILE = 1.0 - 1e-6
CAP_Z = float(ndtri(CAP_QUANTILE))


class HSMM(MarkovModel):
    """Hidden semi-Markov model with Gaussian emissions and explicit durations (eq. 44).

    Args:
        n_states: K.
        duration: "gaussian" or "lognormal" state durations.
        max_duration: cap D of the durations, in steps. None (default): chosen from the
            data and the fitted durations, before every E-step, as the (1 - 1e-6)-quantile
            of the broadest state's duration distribution (at most the longest sequence;
            :meth:`duration_cap`), and each state's pmf is cut further to its own support:
            the durations in either tail holding less than 1e-6 of its mass are dropped
            (``duration_pmf(..., tail=1e-6)``). At most 2e-6 of any state's mass is removed
            (a log-likelihood change of at most ~2e-6 nat per segment) while the recursion
            only spans durations the data make possible. The cost of an E-step is linear in
            each state's duration support. An integer cap keeps the whole of ``1..D``.
        covariance_type: emission covariance type (Fig. 5).
        topology: "left-right" (default: segments in order, the usual model of a discrete
            movement; training sequences end in the last state, which is held when
            generating beyond its duration), "ergodic" (any other state next: no
            self-transitions, eq. 44) or "periodic" (left-right, then K-1 -> 0).
        reg: added to every emission covariance diagonal, in squared data units.
        duration_reg: added to every duration variance, in squared steps ("gaussian") or
            squared log-steps ("lognormal").
        init: "kbins", "kmeans++" or a dict with "means" and optionally "covariances",
            "startprob", "transmat", "duration_mean", "duration_var".
        max_iter, tol: EM stopping, the rule of :mod:`occtrl.models.em`.
        random_state: seed of k-means++ and of sampling.
        verbose: EM progress bar.
    """

    def __init__(
        self,
        n_states: int,
        duration: str = "gaussian",
        max_duration: int | None = None,
        covariance_type: str = "full",
        topology: str = "left-right",
        reg: float = 1e-6,
        duration_reg: float = 1e-3,
        init: str | dict[str, Any] = "kbins",
        max_iter: int = 100,
        tol: float = 1e-6,
        random_state: int | None = None,
        verbose: bool = False,
    ) -> None:
        super().__init__(n_states, covariance_type, topology, reg, init, max_iter, tol, random_state, verbose)
        if duration not in DURATIONS:
            raise InputError(f"duration must be one of {DURATIONS}, got {duration!r}")
        self.duration = duration
        self.max_duration = None if max_duration is None else check_count(max_duration, "max_duration (steps)")
        self.duration_reg = check_real(duration_reg, "duration_reg", strict=True, unit="squared steps or log-steps")

    # ------------------------------------------------------------------ persistence
    def _config(self) -> dict[str, Any]:
        cfg = super()._config()
        cfg.update(duration=self.duration, max_duration=self.max_duration, duration_reg=self.duration_reg)
        return cfg

    def _state(self) -> dict[str, np.ndarray]:
        st = super()._state()
        st.update(duration_mean=self.duration_mean_, duration_var=self.duration_var_, max_duration=np.array(self.max_duration_))
        return st

    def _set_state(self, state: dict[str, np.ndarray]) -> None:
        self.duration_mean_ = np.array(state["duration_mean"], dtype=float)
        self.duration_var_ = np.array(state["duration_var"], dtype=float)
        self.max_duration_ = int(state["max_duration"])
        super()._set_state(state)

    def _size(self) -> str:
        return f"K={self.n_states}, D={self.n_features_}, max_duration={self.max_duration_}" if self._fitted else ""

    # ------------------------------------------------------------------ structure
    def _segment_mask(self) -> np.ndarray:
        """Allowed transitions between consecutive segments."""
        K = self.n_states
        if self.topology == "ergodic":
            return ~np.eye(K, dtype=bool) if K > 1 else np.ones((1, 1), dtype=bool)
        mask = np.eye(K, k=1, dtype=bool)
        if self.topology == "periodic":
            mask[K - 1, 0] = True
        return mask  # left-right: the last state has no successor (the movement ends in it)

    def _generation_transmat(self) -> np.ndarray:
        """Transitions used without an end in sight (activation, filtering, sampling): a
        state without successor (the last of a left-right model) is held, renewing its
        segment, so the activation keeps summing to one after the movement's end."""
        A = self.transmat_.copy()
        dead = A.sum(1) == 0
        A[dead, dead] = 1.0
        return A

    @property
    def duration_pmf_(self) -> np.ndarray:
        """``p_k(d)`` for d = 1..max_duration_, shape (K, max_duration_)."""
        self._check_fitted_or_fitting()
        tail = 1.0 - CAP_QUANTILE if self.max_duration is None else 0.0  # the data rule: per-state caps
        return duration_pmf(self.duration, self.duration_mean_, self.duration_var_, self.max_duration_, tail)

    @property
    def expected_durations_(self) -> np.ndarray:
        """Mean duration of each state in steps (of the capped, discretized pmf), (K,)."""
        return self.duration_pmf_ @ np.arange(1, self.max_duration_ + 1)

    # ------------------------------------------------------------------ EM
    def fit(self, sequences: Any) -> HSMM:
        """Explicit-duration EM on a list of (T_m, D) sequences.

        Raises:
            InputError: non-finite values (naming sequence, sample and dimension),
                different D, or (left-right) a sequence shorter than K.
        """
        self._fit(sequences)
        self._warn_cap()
        return self

    def _warn_cap(self) -> None:
        # mass of the untruncated duration distributions beyond the cap
        cap = self.max_duration_ + 0.5 if self.duration == "gaussian" else np.log(self.max_duration_ + 0.5)
        beyond = ndtr(-(cap - self.duration_mean_) / np.sqrt(self.duration_var_))
        if (beyond > 0.01).any():
            k = int(np.argmax(beyond))
            warnings.warn(
                f"HSMM: {100 * beyond[k]:.1f}% of state {k}'s duration distribution lies beyond "
                f"max_duration={self.max_duration_}; increase it",
                DegenerateDataWarning,
                stacklevel=3,
            )

    def _em_initialize(self, X: np.ndarray, lengths: list[int], rng: np.random.Generator) -> None:
        K = self.n_states
        self._T_max = max(lengths)
        self._init_emissions(X, lengths, rng)
        user = self.init if isinstance(self.init, dict) else {}
        smask = self._start_mask()
        pi = finite_init(user["startprob"], "init['startprob']", (K,)) if "startprob" in user else smask / smask.sum()
        self.startprob_ = pi * smask / (pi * smask).sum()
        mask = self._segment_mask()
        A = finite_init(user["transmat"], "init['transmat']", (K, K)) if "transmat" in user else mask.astype(float)
        A = A * mask
        rows = A.sum(1, keepdims=True)
        self.transmat_ = A / np.where(rows > 0, rows, 1.0)
        seg = np.mean(lengths) / K  # a k-bins segment
        if self.duration == "gaussian":
            mean, var = np.full(K, seg), np.full(K, (seg / 2.0) ** 2)
        else:
            mean, var = np.full(K, np.log(seg)), np.full(K, 0.25)
        self.duration_mean_ = finite_init(user["duration_mean"], "init['duration_mean']", (K,)) if "duration_mean" in user else mean
        self.duration_var_ = finite_init(user["duration_var"], "init['duration_var']", (K,)) if "duration_var" in user else var
        self.state_weights_ = np.full(K, 1.0 / K)
        self.max_duration_ = self.max_duration or self.duration_cap(self._T_max)

    def duration_cap(self, T_max: int) -> int:
        """The data-driven cap of ``max_duration=None``: the :data:`CAP_QUANTILE` quantile
        of the broadest state's current (continuous, untruncated) duration distribution,
        rounded up, between 2 and the longest sequence ``T_max`` (no segment is longer).
        Truncating there removes at most ``1 - CAP_QUANTILE`` of any state's mass."""
        self._check_fitted_or_fitting()
        sd = np.sqrt(self.duration_var_)
        q = self.duration_mean_ + CAP_Z * sd
        top = float(np.max(q if self.duration == "gaussian" else np.exp(np.minimum(q, 700.0))))
        return int(np.clip(np.ceil(top), 2, max(2, T_max)))

    def _em_e_step(self, X: np.ndarray, lengths: list[int]) -> tuple[float, Any]:
        if self.max_duration is None:  # the cap follows the duration model (see duration_cap)
            self.max_duration_ = self.duration_cap(self._T_max)
        log_b, padded = pad_sequences(lengths, self._log_emissions(X))
        ll, gamma, trans, init, dur = segment_forward_backward(log_b, padded, self.startprob_, self.transmat_, self.duration_pmf_)
        self._check_possible(ll)
        return float(ll.sum()), (gamma, trans, init, dur, padded)

    def _check_possible(self, ll: np.ndarray) -> None:
        bad = np.flatnonzero(~np.isfinite(ll))
        if bad.size:
            raise InputError(
                f"HSMM: sequence {bad[0]} has zero probability under the model: with max_duration="
                f"{self.max_duration_} and the {self.topology} topology it cannot be cut into segments "
                "(or every segmentation is more than ~700 nats below the best partial ones: a very poor "
                "initialization); increase max_duration or change init"
            )

    def _em_m_step(self, X: np.ndarray, lengths: list[int], stats: Any) -> None:
        gamma, trans, init, dur, lengths = stats
        g = unpad(gamma, lengths)
        pi = init * self._start_mask()
        if pi.sum() > 0:
            self.startprob_ = pi / pi.sum()
        A = trans * self._segment_mask()
        rows = A.sum(1)
        ok = rows > 0
        self.transmat_[ok] = A[ok] / rows[ok, None]
        n = dur.sum(1)
        seen = n > 10 * np.finfo(float).eps  # an unvisited state keeps its duration model
        d = np.arange(1, dur.shape[1] + 1, dtype=float)
        x = d if self.duration == "gaussian" else np.log(d)
        mean = dur @ x / np.where(seen, n, 1.0)
        var = dur @ x**2 / np.where(seen, n, 1.0) - mean**2
        self.duration_mean_ = np.where(seen, mean, self.duration_mean_)
        self.duration_var_ = np.where(seen, np.maximum(var, 0.0) + self.duration_reg, self.duration_var_)
        self._emission_mstep(X, g)

    # ------------------------------------------------------------------ inference
    def _posteriors(self, sequences: Any, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        self._check_fitted()
        seqs = check_sequences(sequences, name, self.n_features_)
        log_b, lengths = pad_sequences([len(x) for x in seqs], self._log_emissions(np.vstack(seqs)))
        ll, gamma, *_ = segment_forward_backward(log_b, lengths, self.startprob_, self.transmat_, self.duration_pmf_)
        return ll, gamma, lengths

    def score(self, sequences: Any) -> float:
        """Total log-likelihood of a list of sequences (each ending with a segment end)."""
        return float(self._posteriors(sequences, "HSMM.score")[0].sum())

    def score_sequences(self, sequences: Any) -> np.ndarray:
        """Log-likelihood of each sequence, shape (M,)."""
        return self._posteriors(sequences, "HSMM.score")[0]

    def predict_proba(self, sequence: np.ndarray) -> np.ndarray:
        """State posteriors ``p(s_t | x_{1:T})`` of one complete sequence, shape (T, K)."""
        return self._posteriors([sequence], "HSMM.predict_proba")[1][0]

    def predict(self, sequence: np.ndarray) -> np.ndarray:
        """Most probable state at each step of one sequence (posterior argmax), (T,)."""
        return np.argmax(self.predict_proba(sequence), axis=1)

    def activation(self, T: int, observations: np.ndarray | None = None) -> np.ndarray:
        """Forward variable: state activation over a horizon (Fig. 12).

        Without observations, the time-only activation ``p(s_t)`` driven by the initial
        distribution, the transitions and the durations. With a partial sequence
        ``observations`` (T_o, D), T_o <= T, the first T_o rows are the online state
        estimates ``p(s_t | x_{1:t})`` and the rest their prediction without observations.

        Returns:
            shape (T, K), rows summing to one.
        """
        self._check_fitted()
        T = check_horizon(T)
        bt = np.ones((T, 1, self.n_states))
        if observations is not None:
            x = check_sequences([observations], "HSMM.activation(observations)", self.n_features_)[0]
            if len(x) > T:
                raise InputError(f"observations: {len(x)} samples for a horizon of T={T}")
            bt[: len(x), 0] = scaled_likelihoods(self._log_emissions(x))
        return segment_forward(bt, self.startprob_, self._generation_transmat(), self.duration_pmf_)[2][:, 0]

    def forward_step(self, window: np.ndarray | None, x: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """One online step of the explicit-duration forward variable.

        Args:
            window: the previous step's window (max_duration, K) (scaled mass of the
                ongoing segments by remaining duration), or None at the first step.
            x: the new observation (D,), or None to advance in time without observation.

        Returns:
            ``(window, activation)``: the new window and ``p(s_t | x_{1:t})`` (K,).
        """
        self._check_fitted()
        K = self.n_states
        pmf_t = self.duration_pmf_.T  # (D, K)
        if window is None:
            st = self.startprob_
            W = np.zeros_like(pmf_t)
        else:
            W0 = np.asarray(window, dtype=float)
            if W0.shape != pmf_t.shape:
                raise InputError(f"window: expected shape {pmf_t.shape}, got {W0.shape}")
            st = W0[0] @ self._generation_transmat()
            W = np.vstack([W0[1:], np.zeros((1, K))])
        if x is None:
            b = np.ones(K)
        else:
            xv = np.asarray(x, dtype=float).reshape(1, -1)
            if xv.shape[1] != self.n_features_ or not np.isfinite(xv).all():
                raise InputError(f"x: expected a finite ({self.n_features_},) observation, got {np.shape(x)}")
            b = scaled_likelihoods(self._log_emissions(xv)[0])
        q = (W.sum(0) + st) * b
        z = q.sum()
        z = z if z > 0 else 1.0
        W = (W + st * pmf_t) * (b / z)
        return W, q / z

    def state_sequence(self, T: int, method: str = "activation", random_state: Any = None) -> np.ndarray:
        """States for a horizon of T steps without observations.

        Args:
            T: horizon in steps.
            method: "activation" (the most likely state at each step: argmax of
                :meth:`activation`), "mode" (most likely segment chain: start in the most
                probable state, stay for the duration mode, move to the most probable next
                state) or "sample" (segments drawn from the model).
            random_state: seed for "sample" (default: the model's).
        """
        self._check_fitted()
        T = check_horizon(T)
        if method == "activation":
            return np.argmax(self.activation(T), axis=1)
        pmf = self.duration_pmf_
        if method == "mode":
            A = self._generation_transmat()
            s, out = int(np.argmax(self.startprob_)), []
            while len(out) < T:
                out.extend([s] * (int(np.argmax(pmf[s])) + 1))
                s = int(np.argmax(A[s]))
            return np.array(out[:T])
        if method == "sample":
            return self._sample_states(T, as_rng(self.random_state if random_state is None else random_state))
        raise InputError(f"method must be 'activation', 'mode' or 'sample', got {method!r}")

    def _sample_states(self, T: int, rng: np.random.Generator) -> np.ndarray:
        pmf = self.duration_pmf_
        K = self.n_states
        A = self._generation_transmat()
        s, out = rng.choice(K, p=self.startprob_), []
        while len(out) < T:
            out.extend([s] * (int(rng.choice(pmf.shape[1], p=pmf[s])) + 1))
            s = rng.choice(K, p=A[s])
        return np.array(out[:T])

    def sample(self, T: int, random_state: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Draw one sequence of T steps: ``(X (T, D), states (T,))``."""
        self._check_fitted()
        T = check_horizon(T)
        rng = as_rng(self.random_state if random_state is None else random_state)
        states = self._sample_states(T, rng)
        return self._sample_emissions(states, rng), states
