"""Gaussian process regression (chapter section 3.5, eq. 20-24, Fig. 7).

A zero-mean Gaussian process with kernel ``k`` (:mod:`occtrl.models.kernels`) and
observation noise ``Theta^GP`` (eq. 21) is conditioned on data ``{x_t^I, x_t^O}``; the
posterior at new inputs is Gaussian, with the mean and covariance given after eq. (23)
(the joint of eq. 22 conditioned as in eq. 14; the RBF kernel of eq. 24 is one choice of k).
Hyperparameters (the kernel's and the noise) maximize the log marginal likelihood, in log
space, with analytic gradients, by L-BFGS-B from the initial values and ``n_restarts``
random starts. Several outputs ``Y`` (N, O) share the hyperparameters and are independent
given them (the chapter's "each output variable is retrieved individually"): one
Cholesky factor serves all of them, the log marginal likelihood is the sum over outputs,
and every output has the same predictive covariance.

Numerics: every solve goes through the Cholesky factor ``L`` of ``K~ = K + (noise +
jitter) I``; the inverse needed by the gradient comes from ``L`` (LAPACK ``potri``), never
from a general inverse. ``jitter`` is in squared units of the outputs.
"""

from __future__ import annotations

import contextlib
import warnings
from typing import Any

import numpy as np
from scipy.linalg import cho_solve, cholesky, solve_triangular
from scipy.linalg.lapack import dpotri
from scipy.optimize import minimize
from scipy.spatial.distance import squareform

from .._validation import as_array, check_count, check_finite, check_real
from ..exceptions import ConvergenceWarning, DegenerateDataWarning, InputError, SolverError
from ..reference import DEFAULT_REG, Reference
from .base import Model
from .kernels import RBF, Bounds, Constant, Kernel, Periodic, kernel_from_spec

_LOG_2PI = np.log(2.0 * np.pi)

#: Candidates drawn per restart; the most likely ``n_restarts`` of them start L-BFGS-B.
_POOL_PER_RESTART = 8

#: Relative jitters (times the mean diagonal) tried in turn when a predictive or prior
#: covariance, positive semi-definite but rounded to indefinite, must be factored.
_SAMPLE_JITTERS = (0.0, 1e-12, 1e-11, 1e-10, 1e-9, 1e-8, 1e-7, 1e-6)


def _default_kernel(name: str, X: np.ndarray, Y: np.ndarray) -> Kernel:
    """The kernel a name stands for, initialized and bounded from the data's scales."""
    msq = float(np.mean(Y**2)) or 1.0  # zero-mean prior: the output scale is the mean square
    ptp = float(np.mean(np.ptp(X, axis=0))) if X.shape[0] > 1 else 1.0
    ptp = ptp if ptp > 0 else 1.0
    amp = Constant(msq, (1e-5 * msq, 1e5 * msq))
    if name == "rbf":
        ls = 0.1 * ptp
        return amp * RBF(ls, (1e-5 * ptp, 1e5 * ptp))
    if name == "periodic":
        return amp * Periodic(1.0, 0.5 * ptp, period_bounds=(1e-3 * ptp, 1e3 * ptp))
    raise InputError(f"kernel: unknown name {name!r}; use 'rbf', 'periodic' or a Kernel object")


#: Below this many training points the optimization runs with BLAS pinned to one thread:
#: the factorizations are too small to gain from threads, and on a loaded machine
#: OpenBLAS's thread hand-offs made a 40-point fit 10x slower (measured).
_SINGLE_THREAD_BELOW = 1000


def _blas_threads(n: int) -> contextlib.AbstractContextManager[Any]:
    """One BLAS thread for small problems (threadpoolctl, when installed), else no change."""
    if n >= _SINGLE_THREAD_BELOW:
        return contextlib.nullcontext()
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return contextlib.nullcontext()
    return threadpool_limits(1, user_api="blas")


def _chol_jitter(C: np.ndarray, what: str) -> np.ndarray:
    """Lower Cholesky factor of a PSD matrix, adding the smallest jitter of ``_SAMPLE_JITTERS``
    (relative to its mean diagonal) that makes it succeed."""
    scale = float(np.mean(np.diag(C))) if C.size else 1.0
    scale = scale if scale > 0 else 1.0
    eye = np.eye(C.shape[0])
    for rel in _SAMPLE_JITTERS:
        try:
            return cholesky(C + rel * scale * eye, lower=True, check_finite=False)
        except np.linalg.LinAlgError:
            continue
    raise SolverError(f"{what}: covariance is not positive semi-definite (even with jitter {rel:g} x {scale:.3g})")


class GPR(Model):
    """Gaussian process regression with hyperparameters fitted by marginal likelihood.

    Args:
        kernel: a :class:`~occtrl.models.kernels.Kernel` (e.g. ``Constant(1) * RBF(0.5)``),
            its :meth:`~occtrl.models.kernels.Kernel.spec` dict, or a name: ``"rbf"`` is
            ``Constant(c) * RBF(l)`` and ``"periodic"`` is ``Constant(c) * Periodic(1, p)``,
            initialized at fit time from the data (``c`` = mean square of Y, ``l`` = 0.1 and
            ``p`` = 0.5 times the range of X) with bounds relative to those scales.
        noise: noise variance ``Theta^GP`` of eq. (21), in squared units of Y (>= 0; > 0
            unless fixed). None: 1e-2 times the mean square of Y. Added to the diagonal of
            the training Gram matrix only: predictions are of the noise-free function (a
            ``White`` term inside ``kernel`` is, as in scikit-learn, also on the diagonal of
            the predictive covariance).
        noise_bounds: (low, high) in squared units of Y, or ``"fixed"``.
        optimize: fit the hyperparameters (else keep the given ones).
        n_restarts: extra L-BFGS-B runs, started from the most likely of ``8 * n_restarts``
            log-uniform random points within the bounds.
        jitter: always added to the training diagonal, squared units of Y (numerical
            positive definiteness; scikit-learn's default ``alpha``).
        random_state: seed of the restarts.
        max_iter: L-BFGS-B iteration limit per run.

    Attributes (after ``fit``):
        kernel_: the fitted kernel. noise_: fitted noise variance.
        log_marginal_likelihood_value_: its log marginal likelihood (summed over outputs).
        X_train_ (N, D), Y_train_ (N, O), L_ (N, N) lower Cholesky factor of ``K~``,
        alpha_ (N, O) = ``K~^-1 Y``.
    """

    def __init__(
        self,
        kernel: str | Kernel | dict[str, Any] = "rbf",
        noise: float | None = None,
        noise_bounds: Bounds = (1e-10, 1e5),
        optimize: bool = True,
        n_restarts: int = 0,
        jitter: float = 1e-10,
        random_state: int | None = None,
        max_iter: int = 15000,
    ) -> None:
        if isinstance(kernel, dict):
            kernel = kernel_from_spec(kernel)
        if isinstance(kernel, str):
            if kernel not in ("rbf", "periodic"):
                raise InputError(f"kernel: unknown name {kernel!r}; use 'rbf', 'periodic' or a Kernel object")
        elif not isinstance(kernel, Kernel):
            raise InputError(f"kernel: expected a name, a Kernel or a spec dict, got {type(kernel).__name__}")
        self.kernel = kernel
        if isinstance(noise_bounds, str):
            if noise_bounds != "fixed":
                raise InputError(f"noise_bounds: expected (low, high) or 'fixed', got {noise_bounds!r}")
        else:
            lo, hi = (float(b) for b in noise_bounds)
            if not 0 < lo <= hi < np.inf:
                raise InputError(f"noise_bounds: need 0 < low <= high < inf, got {noise_bounds!r}")
            noise_bounds = (lo, hi)
        if noise is not None:
            noise = check_real(noise, "noise (a variance)")
        if noise is not None and noise == 0 and noise_bounds != "fixed":
            raise InputError("noise: 0 is only allowed with noise_bounds='fixed' (it is optimized in log space)")
        jitter = check_real(jitter, "jitter")
        n_restarts = check_count(n_restarts, "n_restarts", minimum=0)
        self.noise = None if noise is None else float(noise)
        self.noise_bounds = noise_bounds
        self.optimize = bool(optimize)
        self.n_restarts = int(n_restarts)
        self.jitter = float(jitter)
        self.random_state = random_state
        self.max_iter = check_count(max_iter, "max_iter")

    # ------------------------------------------------------------------ Model hooks
    def _config(self) -> dict[str, Any]:
        return {
            "kernel": self.kernel if isinstance(self.kernel, str) else self.kernel.spec(),
            "noise": self.noise,
            "noise_bounds": self.noise_bounds if isinstance(self.noise_bounds, str) else list(self.noise_bounds),
            "optimize": self.optimize,
            "n_restarts": self.n_restarts,
            "jitter": self.jitter,
            "random_state": self.random_state if isinstance(self.random_state, (int, type(None))) else None,
            "max_iter": self.max_iter,
        }

    def _state(self) -> dict[str, np.ndarray]:
        return {
            "X_train": self.X_train_,
            "Y_train": self.Y_train_,
            "y_1d": np.array(self._y_1d),
            "kernel_": np.array(self.kernel_.to_json()),
            "noise_": np.array(self.noise_),
        }

    def _set_state(self, state: dict[str, np.ndarray]) -> None:
        self.X_train_ = np.array(state["X_train"], dtype=float)
        self.Y_train_ = np.array(state["Y_train"], dtype=float)
        self._y_1d = bool(state["y_1d"])
        self.kernel_ = kernel_from_spec(str(state["kernel_"]))
        self.noise_ = float(state["noise_"])
        self._factor()

    def __repr__(self) -> str:  # the kernel as an expression, not as its spec dict
        cfg = self._config()
        cfg["kernel"] = self.kernel
        args = ", ".join(f"{k}={v!r}" for k, v in cfg.items())
        return f"GPR({args}) [{self._size() if self._fitted else 'not fitted'}]"

    def _size(self) -> str:
        if not self._fitted:
            return ""
        return f"N={self.X_train_.shape[0]}, kernel_={self.kernel_!r}, noise_={self.noise_:.3g}"

    # ------------------------------------------------------------------ inputs
    def _inputs(self, X: Any, name: str) -> np.ndarray:
        X = as_array(X, name)
        if X.ndim == 1:
            X = X[:, None]
        if X.ndim != 2 or X.shape[0] == 0:
            raise InputError(f"{name}: expected shape (N, D) or (N,) with N >= 1, got {X.shape}")
        check_finite(X, name)
        if self._fitted and X.shape[1] != self.X_train_.shape[1]:
            raise InputError(f"{name}: {X.shape[1]} input dimensions, the model was fitted on {self.X_train_.shape[1]}")
        return X

    # ------------------------------------------------------------------ likelihood
    @property
    def _noise_free(self) -> bool:
        return not isinstance(self.noise_bounds, str)

    def _split(self, kernel: Kernel, theta: np.ndarray, noise: float) -> tuple[Kernel, float]:
        p = kernel.n_dims
        k = kernel.clone_with_theta(theta[:p])
        return k, (float(np.exp(theta[p])) if self._noise_free else noise)

    def _lml(
        self, kernel: Kernel, noise: float, X: np.ndarray, Y: np.ndarray, eval_gradient: bool
    ) -> tuple[float, np.ndarray | None]:
        """Log marginal likelihood (summed over outputs) and its gradient w.r.t.
        ``[kernel.theta, log noise]`` (the last entry only when the noise is free)."""
        N, O = Y.shape
        g = kernel.gram(X, eval_gradient)
        K = squareform(g.off, checks=False) if N > 1 else np.zeros((1, 1))
        K[np.diag_indices_from(K)] = g.diag + (noise + self.jitter)  # eq. (21)
        n_grad = kernel.n_dims + int(self._noise_free)
        try:
            L = cholesky(K, lower=True, overwrite_a=True, check_finite=False)
        except np.linalg.LinAlgError:
            return -np.inf, (np.zeros(n_grad) if eval_gradient else None)
        alpha = cho_solve((L, True), Y, check_finite=False)
        lml = -0.5 * float(np.sum(Y * alpha)) - O * float(np.log(np.diag(L)).sum()) - 0.5 * N * O * _LOG_2PI
        if not eval_gradient:
            return lml, None
        # d lml / d theta_j = 0.5 tr(W dK~/dtheta_j), W = alpha alpha^T - O K~^-1 (summed over
        # outputs); with condensed K: 0.5 (2 W_off . dK_off + W_diag . dK_diag)
        Kinv, info = dpotri(L, lower=1)  # lower triangle of K~^-1 from L
        if info != 0:
            return -np.inf, np.zeros(n_grad)
        W = alpha @ alpha.T
        W -= O * Kinv.T  # only the upper triangle and the diagonal are read below
        w_diag = np.diag(W).copy()
        grad = np.empty(n_grad)
        if kernel.n_dims:
            w_off = squareform(W, force="tovector", checks=False) if N > 1 else np.zeros(0)
            grad[: kernel.n_dims] = g.d_off @ w_off + 0.5 * (g.d_diag @ w_diag)
        if self._noise_free:
            grad[-1] = 0.5 * noise * float(w_diag.sum())  # dK~/dlog noise = noise I
        return lml, grad

    def log_marginal_likelihood(
        self, theta: np.ndarray | None = None, eval_gradient: bool = False
    ) -> float | tuple[float, np.ndarray]:
        """Log marginal likelihood ``log p(Y | X, theta)`` of the training data.

        Args:
            theta: log-space hyperparameters ``[kernel_.theta, log noise]`` (the noise entry
                only when ``noise_bounds`` is not "fixed"), shape (p,); None: the fitted ones.
            eval_gradient: also return the gradient w.r.t. theta, shape (p,).
        """
        self._check_fitted()
        if theta is None:
            if not eval_gradient:
                return self.log_marginal_likelihood_value_
            theta = self.theta_
        theta = np.asarray(theta, dtype=float).ravel()
        if theta.size != self.theta_.size:
            raise InputError(f"theta: expected {self.theta_.size} values, got {theta.size}")
        k, noise = self._split(self.kernel_, theta, self.noise_)
        lml, grad = self._lml(k, noise, self.X_train_, self.Y_train_, eval_gradient)
        return (lml, grad) if eval_gradient else lml

    @property
    def theta_(self) -> np.ndarray:
        """Fitted log-space hyperparameters ``[kernel_.theta, log noise_]``."""
        self._check_fitted()
        t = self.kernel_.theta
        return np.append(t, np.log(self.noise_)) if self._noise_free else t

    # ------------------------------------------------------------------ fit
    def fit(self, X: Any, Y: Any) -> GPR:
        """Condition on data and (if ``optimize``) fit the hyperparameters.

        Args:
            X: inputs, shape (N, D) or (N,).
            Y: outputs, shape (N, O) or (N,).

        Returns:
            self.
        """
        self._fitted = False  # a refit may change the input dimension
        X = self._inputs(X, "X")
        Yv = as_array(Y, "Y")
        if Yv.ndim not in (1, 2) or Yv.shape[0] != X.shape[0]:
            raise InputError(f"Y: expected shape ({X.shape[0]},) or ({X.shape[0]}, O), got {Yv.shape}")
        check_finite(Yv, "Y")
        self._y_1d = Yv.ndim == 1
        Y2 = Yv[:, None] if self._y_1d else Yv

        kernel = _default_kernel(self.kernel, X, Y2) if isinstance(self.kernel, str) else self.kernel
        if self.noise is not None:
            noise = self.noise
        else:
            noise = 1e-2 * (float(np.mean(Y2**2)) or 1.0)
        if self._noise_free:
            noise = float(np.clip(noise, *self.noise_bounds))

        theta0 = kernel.theta
        bounds = kernel.bounds
        if self._noise_free:
            theta0 = np.append(theta0, np.log(noise))
            bounds = np.vstack([bounds, np.log(self.noise_bounds)])

        if self.optimize and theta0.size:
            def objective(theta: np.ndarray) -> tuple[float, np.ndarray]:
                k, nz = self._split(kernel, theta, noise)
                lml, grad = self._lml(k, nz, X, Y2, True)
                return -lml, -grad

            best: tuple[float, np.ndarray] | None = None
            with _blas_threads(X.shape[0]):
                starts = [np.clip(theta0, bounds[:, 0], bounds[:, 1])] + self._restart_points(kernel, noise, X, Y2, bounds)
                for start in starts:
                    res = minimize(
                        objective, start, jac=True, method="L-BFGS-B", bounds=bounds,
                        options={"maxiter": self.max_iter},
                    )
                    if res.status == 1:
                        warnings.warn(f"GPR: L-BFGS-B stopped at max_iter={self.max_iter}", ConvergenceWarning, stacklevel=2)
                    if np.isfinite(res.fun) and (best is None or res.fun < best[0]):
                        best = (float(res.fun), res.x)
            if best is None:
                raise SolverError("GPR: the Gram matrix was not positive definite at any start; increase noise or jitter")
            theta = best[1]
        else:
            theta = theta0
        self.kernel_, self.noise_ = self._split(kernel, theta, noise)
        self.X_train_, self.Y_train_ = X, Y2
        self._factor()
        self._mark_fitted()
        return self

    def _restart_points(
        self, kernel: Kernel, noise: float, X: np.ndarray, Y: np.ndarray, bounds: np.ndarray
    ) -> list[np.ndarray]:
        """``n_restarts`` starting points: the best of ``_POOL_PER_RESTART`` times as many
        log-uniform candidates within the bounds, ranked by their likelihood (one Cholesky
        each, no gradient) -- cheap next to an L-BFGS-B run, and it avoids wasting restarts
        in flat or ill-conditioned regions (periodic kernels are multimodal)."""
        if self.n_restarts == 0:
            return []
        rng = np.random.default_rng(self.random_state)
        pool = rng.uniform(bounds[:, 0], bounds[:, 1], size=(_POOL_PER_RESTART * self.n_restarts, bounds.shape[0]))
        scores = np.array([self._lml(*self._split(kernel, t, noise), X, Y, False)[0] for t in pool])
        best = np.argsort(-scores, kind="stable")[: self.n_restarts]
        return [pool[i] for i in best]

    def _factor(self) -> None:
        """Cholesky factor and weights at the fitted hyperparameters."""
        X, Y = self.X_train_, self.Y_train_
        K = self.kernel_(X)
        K[np.diag_indices_from(K)] += self.noise_ + self.jitter
        try:
            L = cholesky(K, lower=True, check_finite=False)
        except np.linalg.LinAlgError:
            warnings.warn(
                "GPR: training Gram matrix not positive definite (repeated inputs without noise?); "
                "adding jitter", DegenerateDataWarning, stacklevel=3,
            )
            L = _chol_jitter(K, "GPR training Gram matrix")
        self.L_ = L
        self.alpha_ = cho_solve((L, True), Y, check_finite=False)
        N, O = Y.shape
        self.log_marginal_likelihood_value_ = (
            -0.5 * float(np.sum(Y * self.alpha_)) - O * float(np.log(np.diag(L)).sum()) - 0.5 * N * O * _LOG_2PI
        )

    # ------------------------------------------------------------------ predict
    def predict(
        self, Xs: Any, return_std: bool = False, return_cov: bool = False
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Posterior mean and optionally standard deviation or covariance (eq. 23).

        Args:
            Xs: new inputs, shape (Ns, D) or (Ns,).
            return_std: also return the predictive standard deviation, shape (Ns,).
            return_cov: also return the predictive covariance, shape (Ns, Ns).

        Returns:
            mean, shape (Ns, O) (or (Ns,) when fitted on a 1-D Y), and std or cov, shared by
            all outputs (they share the hyperparameters).
        """
        self._check_fitted()
        if return_std and return_cov:
            raise InputError("predict: ask for return_std or return_cov, not both")
        Xs = self._inputs(Xs, "Xs")
        Ks = self.kernel_(Xs, self.X_train_)  # K(x*, x) (Ns, N)
        mean = Ks @ self.alpha_  # mu* of eq. (23), zero prior mean
        mean = mean[:, 0] if self._y_1d else mean
        if not (return_std or return_cov):
            return mean
        V = solve_triangular(self.L_, Ks.T, lower=True, check_finite=False)  # L^-1 K(x, x*)
        if return_cov:
            cov = self.kernel_(Xs) - V.T @ V  # Sigma* of eq. (23)
            return mean, 0.5 * (cov + cov.T)
        var = self.kernel_.diag(Xs) - np.einsum("ij,ij->j", V, V)
        return mean, np.sqrt(np.maximum(var, 0.0))  # rounding can leave -1e-16

    # ------------------------------------------------------------------ samples (Fig. 7)
    def _n_outputs(self) -> int | None:
        return None if (not self._fitted or self._y_1d) else self.Y_train_.shape[1]

    def _draw(self, mean: np.ndarray, cov: np.ndarray, n: int, random_state: Any, what: str) -> np.ndarray:
        n = check_count(n, f"{what}: n")
        L = _chol_jitter(cov, what)
        rng = np.random.default_rng(random_state)
        O = self._n_outputs()
        z = rng.standard_normal((int(n), cov.shape[0], O or 1))
        s = np.einsum("ij,njo->nio", L, z)
        s += mean.reshape(1, cov.shape[0], -1)
        return s[..., 0] if O is None else s

    def sample_prior(self, Xs: Any, n: int = 1, random_state: int | np.random.Generator | None = None) -> np.ndarray:
        """Functions drawn from the prior ``N(0, K(x*, x*))`` (Fig. 7, first column).

        Uses the fitted kernel after ``fit``, else the given kernel object (a named kernel
        is only defined once it has seen data).

        Args:
            Xs: inputs, shape (Ns, D) or (Ns,).
            n: number of samples.
            random_state: seed or generator.

        Returns:
            samples, shape (n, Ns) (or (n, Ns, O) when fitted on O outputs).
        """
        if self._fitted:
            kernel = self.kernel_
        elif isinstance(self.kernel, Kernel):
            kernel = self.kernel
        else:
            raise InputError(f"sample_prior: kernel {self.kernel!r} is initialized from data; fit first or pass a Kernel")
        Xs = self._inputs(Xs, "Xs")
        return self._draw(np.zeros(Xs.shape[0]), kernel(Xs), n, random_state, "sample_prior")

    def sample_posterior(self, Xs: Any, n: int = 1, random_state: int | np.random.Generator | None = None) -> np.ndarray:
        """Functions drawn from the posterior ``N(mu*, Sigma*)`` (eq. 23, Fig. 7 middle).

        Args:
            Xs: inputs, shape (Ns, D) or (Ns,).
            n: number of samples.
            random_state: seed or generator.

        Returns:
            samples, shape (n, Ns) (or (n, Ns, O) when fitted on O outputs).
        """
        mean, cov = self.predict(Xs, return_cov=True)
        return self._draw(mean, cov, n, random_state, "sample_posterior")

    # ------------------------------------------------------------------ reference
    def reference(self, Xs: Any, *, dt: float | None = None, reg: float = DEFAULT_REG) -> Reference:
        """The posterior as a tracking reference: targets and per-step precisions.

        Step t gets the mean ``mu*_t`` (O,) and the precision ``(var*_t + reg)^-1 I_O`` of the
        predictive marginal (outputs independent, shared variance).

        Args:
            Xs: inputs of the T steps (usually time), shape (T, D) or (T,) (the one model
                whose reference takes its queries instead of a horizon T).
            dt: time step of the reference in seconds, if any.
            reg: added to the predictive variances before inversion, squared units of Y.

        Returns:
            ``Reference(mu (T, O), Q (T, O, O), cov (T, O, O))``.
        """
        mean, std = self.predict(Xs, return_std=True)
        mean = mean[:, None] if mean.ndim == 1 else mean
        O = mean.shape[1]
        cov = (std**2)[:, None, None] * np.eye(O)
        return Reference.from_covariances(mean, cov, reg=reg, dt=dt)


__all__ = ["GPR"]
