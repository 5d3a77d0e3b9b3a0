"""Expectation-maximization, written once for GMM, TP-GMM, HMM, HSMM and TP-HSMM.

:class:`EMModel` holds what the five models share: the validation of the EM settings,
the loop, the stopping rule, the :class:`~occtrl.exceptions.ConvergenceWarning`, the
re-seeding hook, the summary of degenerate-data warnings, the progress line, and the
internal normalization of the data. A model supplies the steps:

- ``_em_initialize(X, context, rng)``: initial parameters (normalized units),
- ``_em_e_step(X, context) -> (log_lik, stats)``: total log-likelihood of the data under
  the current parameters and the sufficient statistics of the next M-step,
- ``_em_m_step(X, context, stats)``: new parameters,
- ``_em_reseed(X, context, stats) -> int`` (optional): repairs after an M-step (e.g. an
  empty component moved to the worst-explained sample), returns how many were made,
- ``_em_restore(center, scale)``: maps the fitted parameters back to data units.

**Stopping rule** (the same for every model): EM runs at most ``max_iter`` M-steps; after
the E-step of iteration ``i >= 1`` it stops when the total log-likelihood changed by at most
``tol`` relative to its previous value, ``|L_i - L_{i-1}| <= tol * max(1, |L_{i-1}|)`` (the
floor of 1 nat keeps the rule meaningful near ``L = 0``). ``tol = 0`` disables it (exactly
``max_iter`` iterations, no warning); with ``tol > 0`` and ``max_iter > 0``, not meeting it
gives a :class:`~occtrl.exceptions.ConvergenceWarning`. ``log_likelihood_history_[i]`` is
``L_i``, entry 0 the initialization, so it has ``n_iter_ + 1`` entries.

**Normalization.** EM is equivariant under translations and scalings of the data, but
floating point is not: data at 1e12 lose every digit of their spread in ``x^2 - mu^2``.
The loop therefore runs on ``(X - c) / s`` with ``c`` the data's mean (when they sit
farther from the origin than they spread, else 0) and ``s`` a power of two close to their
largest deviation from ``c`` (dividing by it is exact), with ``reg`` divided by ``s^2``;
the log-likelihoods are reported in data units (``- X.size log s``) and the parameters
are mapped back at the end, so results do not depend on the units (up to the convergence
test, which is relative to ``|L|``). Data whose spread is beyond ``1e150`` (their squares,
the covariances, would overflow) or below ``1e-150`` (underflow) are rejected with a
message. Covariances are kept positive definite during the fit (eigenvalues at least
:data:`VARIANCE_FLOOR` in normalized units, with a
:class:`~occtrl.exceptions.DegenerateDataWarning` when that floor acts).
"""

from __future__ import annotations

import contextlib
import os
import sys
import warnings
from collections.abc import Iterator
from typing import Any

import numpy as np

from .._validation import check_count, check_real, check_spread
from ..exceptions import ConvergenceWarning, DegenerateDataWarning, InputError
from ..progress import Progress, stage
from .base import Model
from .init import as_rng

#: Variance floor during a fit, in normalized units (the square of the data's largest
#: deviation from their mean is between 1 and 4 there): covariances stay positive definite
#: with eigenvalues at least this, also with ``reg = 0`` on degenerate data.
VARIANCE_FLOOR = 1e-12

_PACKAGE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def warn_caller(message: str, category: type[Warning]) -> None:
    """``warnings.warn`` attributed to the first frame outside occtrl (the user's call of
    ``fit``, however deep inside the package the warning arises)."""
    level, frame = 2, sys._getframe(1)  # stacklevel 2 is this function's caller
    while frame is not None and (frame.f_code.co_filename.startswith(_PACKAGE) or frame.f_code.co_filename == contextlib.__file__):
        frame, level = frame.f_back, level + 1
    warnings.warn(message, category, stacklevel=level)


def check_random_state(random_state: Any) -> int | np.random.Generator | None:
    """None, a non-negative integer seed or a ``numpy.random.Generator``."""
    if random_state is None or isinstance(random_state, np.random.Generator):
        return random_state
    if isinstance(random_state, (bool, np.bool_)) or not isinstance(random_state, (int, np.integer)) or random_state < 0:
        raise InputError(f"random_state must be None, a non-negative integer seed or a numpy Generator, got {random_state!r}")
    return int(random_state)


def normalization(X: np.ndarray, name: str = "X") -> tuple[np.ndarray, float]:
    """Center and scale of the internal normalization ``(X - c) / s``.

    ``c`` is the mean over axis 0 (shape ``X.shape[1:]``) when the data sit farther from
    the origin than they spread (where ``x^2 - mu^2`` forms cancel), else 0 (data near the
    origin are left where they are, bit for bit); ``s`` is the power of two with
    ``max |X - c| / s`` in [1, 2) (1 for constant data), so dividing by it is exact.

    Raises:
        InputError: a spread outside :data:`~occtrl._validation.SPREAD_RANGE`.
    """
    spread = check_spread(X, name)
    mean = X.mean(axis=0)
    center = mean if np.abs(mean).max(initial=0.0) > spread else np.zeros_like(mean)
    if spread == 0.0:
        return center, 1.0
    return center, float(np.ldexp(1.0, np.frexp(float(np.abs(X - center).max()))[1] - 1))


class EMModel(Model):
    """Base of the models fitted by EM; see the module docstring for the contract.

    Settings stored by :meth:`_set_em_settings`: ``max_iter``, ``tol``, ``random_state``,
    ``verbose``. Fitted attributes set by :meth:`_run_em`: ``log_likelihood_history_``,
    ``n_iter_``, ``converged_``, ``n_reseeded_``.
    """

    #: Normalization of the running fit (see the module docstring): center and scale.
    _em_center: Any = 0.0
    _em_scale: float = 1.0

    #: Bound on the re-seedings of one fit, per component (a fit that keeps needing them
    #: has fewer distinct points than components).
    _RESEEDS_PER_COMPONENT = 2

    def _set_em_settings(self, max_iter: Any, tol: Any, random_state: Any, verbose: Any) -> None:
        self.max_iter = check_count(max_iter, "max_iter", minimum=0)
        self.tol = check_real(tol, "tol", unit="relative change of the log-likelihood")
        self.random_state = check_random_state(random_state)
        self.verbose = bool(verbose)

    def _em_settings_config(self) -> dict[str, Any]:
        rs = self.random_state if isinstance(self.random_state, (int, type(None))) else None
        return {"max_iter": self.max_iter, "tol": self.tol, "random_state": rs, "verbose": self.verbose}

    def __repr__(self) -> str:  # given init arrays would flood the repr
        cfg = self._config()
        if not isinstance(cfg.get("init", ""), str):
            cfg["init"] = "<given>"
        args = ", ".join(f"{k}={v!r}" for k, v in cfg.items())
        size = self._size() if self._fitted else ""
        return f"{type(self).__name__}({args}) [{size or ('fitted' if self._fitted else 'not fitted')}]"

    def _em_state(self) -> dict[str, np.ndarray]:
        """The fit's record, for ``Model._state``."""
        return {
            "log_likelihood_history": np.asarray(self.log_likelihood_history_, dtype=float),
            "n_iter": np.array(self.n_iter_),
            "converged": np.array(self.converged_),
            "n_reseeded": np.array(self.n_reseeded_),
        }

    def _set_em_state(self, state: dict[str, np.ndarray]) -> None:
        self.log_likelihood_history_ = np.asarray(state["log_likelihood_history"], dtype=float).tolist()
        self.n_iter_ = int(state["n_iter"])
        self.converged_ = bool(state["converged"])
        self.n_reseeded_ = int(state["n_reseeded"])

    # ------------------------------------------------------------------ hooks
    def _em_initialize(self, X: np.ndarray, context: Any, rng: np.random.Generator) -> None:
        raise NotImplementedError

    def _em_e_step(self, X: np.ndarray, context: Any) -> tuple[float, Any]:
        raise NotImplementedError

    def _em_m_step(self, X: np.ndarray, context: Any, stats: Any) -> None:
        raise NotImplementedError

    def _em_reseed(self, X: np.ndarray, context: Any, stats: Any) -> int:
        return 0

    def _em_restore(self, center: np.ndarray, scale: float) -> None:
        raise NotImplementedError

    def _em_n_components(self) -> int:
        raise NotImplementedError

    # ------------------------------------------------------------------ normalized units
    @property
    def _fit_reg(self) -> float:
        """``reg`` in the normalized units of the running fit."""
        return self.reg / self._em_scale**2

    def _to_fit_means(self, means: np.ndarray) -> np.ndarray:
        """User-given means (data units) in the normalized units of the running fit."""
        return (means - self._em_center.reshape(means.shape[1:])) / self._em_scale

    def _to_fit_cov(self, cov: np.ndarray) -> np.ndarray:
        return cov / self._em_scale**2

    # ------------------------------------------------------------------ the loop
    def _run_em(self, X: np.ndarray, context: Any = None, name: str = "X") -> Any:
        """Normalize ``X``, initialize, iterate; return the statistics of the last E-step
        (computed with the final parameters)."""
        label = type(self).__name__
        center, scale = normalization(X, name)
        self._em_center, self._em_scale = center, scale
        Xn = (X - center) / scale
        shift = -X.size * np.log(scale)  # log-likelihood of X = that of Xn + shift
        rng = as_rng(self.random_state)
        history: list[float] = []
        self.converged_, self.n_reseeded_ = False, 0
        max_reseed = self._RESEEDS_PER_COMPONENT * self._em_n_components()
        with self._degenerate_summary(label):
            self._em_initialize(Xn, context, rng)
            bar = Progress(range(self.max_iter + 1), f"{label} EM", enabled=self.verbose)
            for it in bar:
                ll, stats = self._em_e_step(Xn, context)
                history.append(float(ll) + shift)
                bar.info = f"log-lik {history[-1]:.6g}"
                if it > 0 and self.tol > 0 and abs(history[-1] - history[-2]) <= self.tol * max(1.0, abs(history[-2])):
                    self.converged_ = True
                    break
                if it == self.max_iter:
                    break
                self._em_m_step(Xn, context, stats)
                if self.n_reseeded_ < max_reseed:
                    self.n_reseeded_ += self._em_reseed(Xn, context, stats)
        self._em_restore(center, scale)
        self.log_likelihood_history_ = history
        self.n_iter_ = len(history) - 1
        stage(
            f"{label}.fit: {self.n_iter_} iterations, log-likelihood {history[-1]:.6g}" + (" (converged)" if self.converged_ else ""),
            enabled=self.verbose,
        )
        if not self.converged_ and self.max_iter > 0 and self.tol > 0:
            rel = abs(history[-1] - history[-2]) / max(1.0, abs(history[-2]))
            warn_caller(f"{label}.fit: not converged after {self.max_iter} iterations (relative change {rel:.3g} > tol={self.tol:g})", ConvergenceWarning)
        return stats

    @contextlib.contextmanager
    def _degenerate_summary(self, label: str) -> Iterator[None]:
        """Collect the :class:`DegenerateDataWarning` raised during a fit into one warning
        (with the number of re-seedings); other warnings pass through unchanged."""
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", DegenerateDataWarning)
            yield
        degenerate = [w for w in caught if issubclass(w.category, DegenerateDataWarning)]
        for w in caught:
            if not issubclass(w.category, DegenerateDataWarning):
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        if degenerate or self.n_reseeded_:
            msgs = sorted({str(w.message) for w in degenerate})
            extra = [f"{self.n_reseeded_} component re-seeding(s)"] if self.n_reseeded_ else []
            warn_caller(f"{label}.fit: degenerate data: " + "; ".join(msgs + extra), DegenerateDataWarning)
