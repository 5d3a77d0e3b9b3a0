"""SEDS: stable estimator of dynamical systems (chapter section 3.8; Khansari-Zadeh &
Billard 2011), formulated in CasADi and solved by IPOPT.

The GMM on ``[x, xdot]`` is reparametrized so that the chapter's stability constraints hold
for every value of the decision variables (no constraint is left to the solver):

- ``A_k = -(B_k B_k^T + eps I) + (S_k - S_k^T)`` with ``B_k`` lower triangular and ``S_k``
  strictly lower triangular: ``A_k + A_k^T = -2 (B_k B_k^T + eps I)`` is negative definite
  with eigenvalues at most ``-2 eps``;
- ``b_k = -A_k x*`` (one attractor for all components), i.e. ``mu_k^xdot = A_k (mu_k^x - x*)``;
- covariances through upper Cholesky factors of their precisions with log-diagonals,
  priors through a softmax.

With these, the joint density of component k factors as
``N(x | mu_k, S_k^x) N(xdot | A_k (x - x*), S_k^{xdot|x})`` and eq. 45 gives
``f(x) = sum_k h_k(x) A_k (x - x*)``, globally asymptotically stable at ``x*`` (Lyapunov
function ``V = |x - x*|^2``: ``Vdot = sum_k h_k (x - x*)^T (A_k + A_k^T) (x - x*) < 0``).
Both objectives of the original method are available: the log-likelihood of the joint
``[x, xdot]`` data and the mean squared velocity error. The optimization is warm-started
from an EM fit whose ``A_k`` are replaced by the best stable ones for its activations
(:func:`stable_regression`: with the Gaussians fixed, the velocity error is a convex
quadratic in the ``A_k`` over a convex set, solved to its global optimum). Projecting EM's
own regression matrices onto the stable set instead (they fit ``xdot`` with a free offset,
which ``b_k = -A_k x*`` removes): on LASA Sine (K = 6, 300 iterations) all five starts then
ended at objectives 0.36-0.37 and 7.2 mm/s test RMSE, against 0.020-0.042 and 2.6 mm/s from
the convex start (MATLAB SEDS: 2.62).
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
import threading
import warnings
from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

from .._validation import check_count, check_real
from ..data import Demo, Demos
from ..exceptions import ConvergenceWarning, InputError
from .component_selection import select_n_components
from .gmr_ds import LinearMixture, fit_joint_gmm
from .policy import Policy
from .training_data import training_data

OBJECTIVES = ("mse", "likelihood")

#: IPOPT solvers by problem structure (data are a parameter): built, and JIT-compiled, once per process.
_SOLVERS: dict[tuple[Any, ...], tuple[Any, Any, np.ndarray, np.ndarray]] = {}


def _jit_dir() -> str:
    """A private temporary folder of this process for CasADi's generated C code and shared
    objects; removed at exit."""
    global _JIT_DIR
    if _JIT_DIR is None:
        _JIT_DIR = tempfile.mkdtemp(prefix="occtrl_seds_jit_")
        atexit.register(shutil.rmtree, _JIT_DIR, True)
    return _JIT_DIR


_JIT_DIR: str | None = None
_JIT_LOCK = threading.Lock()


def _tri_indices(D: int, strict: bool = False, upper: bool = False) -> tuple[np.ndarray, np.ndarray]:
    i, j = np.tril_indices(D, -1 if strict else 0)
    return (j, i) if upper else (i, j)


def _unpack_tri(p: Any, D: int, strict: bool, upper: bool, log_diag: bool) -> Any:
    """Symbolic triangular matrix from its entries (diagonal as log when ``log_diag``)."""
    M = ca.MX.zeros(D, D) if isinstance(p, ca.MX) else ca.SX.zeros(D, D)
    rows, cols = _tri_indices(D, strict, upper)
    for n, (r, c) in enumerate(zip(rows, cols)):
        M[int(r), int(c)] = ca.exp(p[n]) if (log_diag and r == c) else p[n]
    return M


def _pack_tri(M: np.ndarray, strict: bool, upper: bool, log_diag: bool) -> np.ndarray:
    rows, cols = _tri_indices(M.shape[0], strict, upper)
    v = M[rows, cols].astype(float)
    if log_diag:
        v[rows == cols] = np.log(v[rows == cols])
    return v


def stable_regression(h: np.ndarray, x: np.ndarray, v: np.ndarray, margin: float, n_iter: int = 2000) -> np.ndarray:
    """The stable linear systems that best explain the velocities for fixed activations:

        min_A  1/N sum_n |sum_k h_nk A_k x_n - v_n|^2   s.t.  A_k + A_k^T <= -2 margin I,

    a convex problem (a quadratic over a convex set; the velocity-error objective of SEDS with
    the Gaussians held fixed), solved by accelerated projected gradient (FISTA). The
    projection onto the set is exact and per component: the symmetric part's eigenvalues
    clipped at ``-margin``, the skew part kept (the two parts are orthogonal).

    Args:
        h: activations ``h_k(x_n)``, shape (N, K).
        x: positions relative to the target, shape (N, D).
        v: velocities, shape (N, D).
        margin: ``> 0``, in the units of ``v / x`` (1/s).
        n_iter: iterations, a fixed number: no data-dependent stopping rule, so the result
            is a smooth function of the data (equivariant to a change of units to round-off,
            where a tolerance test would stop scaled copies at different iterations).

    Returns:
        ``A``, shape (K, D, D).
    """
    N, K = h.shape
    D = x.shape[1]
    if not margin > 0:
        raise InputError(f"stable_regression: margin must be > 0, got {margin}")
    Z = (h[:, :, None] * x[:, None, :]).reshape(N, K * D)  # f_n,i = sum_(k,j) A_k[i, j] Z[n, (k, j)]
    G = Z.T @ Z / N  # the same Gram matrix for every output dimension i
    C = Z.T @ v / N  # (K D, D)
    step = 1.0 / max(float(np.linalg.eigvalsh(G)[-1]), 1e-300)

    def project(T: np.ndarray) -> np.ndarray:  # T: (K D, D) = stacked A_k^T
        A = T.reshape(K, D, D).transpose(0, 2, 1)
        sym, skew = 0.5 * (A + A.transpose(0, 2, 1)), 0.5 * (A - A.transpose(0, 2, 1))
        lam, U = np.linalg.eigh(sym)
        sym = np.einsum("kij,kj,klj->kil", U, np.minimum(lam, -margin), U)
        return (sym + skew).transpose(0, 2, 1).reshape(K * D, D)

    T = project(np.linalg.lstsq(G + 1e-12 * np.eye(K * D), C, rcond=None)[0])
    Y, t = T.copy(), 1.0
    for _ in range(int(n_iter)):
        T_new = project(Y - step * (G @ Y - C))
        t_new = 0.5 * (1.0 + np.sqrt(1.0 + 4.0 * t * t))
        Y = T_new + ((t - 1.0) / t_new) * (T_new - T)
        T, t = T_new, t_new
    return T.reshape(K, D, D).transpose(0, 2, 1)


class SEDS(Policy):
    """Stable GMR dynamical system, optimized by IPOPT under the SEDS constraints.

    Args:
        n_components: K, or ``"bic"``: selected at ``fit`` as ds-opt does for its published
            SEDS statistics (:mod:`occtrl.ds.component_selection`: the elbow of the BIC curve
            of joint GMMs on every second training sample, K = 1..``k_max``).
        objective: ``"mse"`` (velocity error, the more accurate) or ``"likelihood"``.
        eps: stability margin in 1/s: eigenvalues of ``A_k + A_k^T`` are ``<= -2 eps``.
        reg: covariance regularization of the EM warm start, in squared data units.
        subsample: keep every ``subsample``-th sample of each demo.
        max_iter: IPOPT iterations.
        hessian: ``"limited-memory"`` (L-BFGS) or ``"exact"``.
        random_state: seed of the warm-start GMM.
        log_var_bounds: bounds of the log-diagonals of the precision Cholesky factors in
            normalized units: standard deviations stay within [e^-b, e^b] times the RMS
            distance of the data to the target (the likelihood objective otherwise turns a
            component into an infinitely wide "explain-away" term).
        jit: compile the NLP to C (CasADi ``jit``, about 4x faster iterations, compiled
            once per process and problem size); ``"auto"`` when a C compiler is on PATH.
        k_max: largest K tried by ``n_components="bic"``.
        n_init: optimizations from different warm starts (the first from EM on equal time
            segments of the demos, the others from EM with k-means++ seeds); the lowest
            objective is kept. SEDS is non-convex: on LASA single starts land 2-3x apart in
            test error.
        init_margin: stability margin of the warm start's ``A_k`` (:func:`stable_regression`),
            in 1/s in normalized units (``max(2 eps, init_margin)``); IPOPT may then go down
            to ``eps``. On 6 LASA shapes 0.05 gave lower test RMSE than 2 eps on 5 (Saeghe
            5.37 against 6.85 mm/s).

    Attributes (after ``fit``):
        n_components_: the K used; ``bic_``: the BIC curve (K = 1..k_max) when selected.
    """

    has_energy = True

    def __init__(
        self,
        n_components: int | str = 8,
        objective: str = "mse",
        eps: float = 1e-3,
        reg: float = 1e-3,
        subsample: int = 10,
        max_iter: int = 300,
        hessian: str = "limited-memory",
        random_state: int | None = 0,
        log_var_bounds: float = 4.0,
        jit: bool | str = "auto",
        k_max: int = 15,
        n_init: int = 1,
        init_margin: float = 0.05,
    ) -> None:
        if objective not in OBJECTIVES:
            raise InputError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
        if not eps > 0:
            raise InputError(f"eps must be > 0 (1/s), got {eps}")
        if hessian not in ("limited-memory", "exact"):
            raise InputError(f"hessian must be 'limited-memory' or 'exact', got {hessian!r}")
        if n_components != "bic":
            n_components = check_count(n_components, "n_components (a positive integer or 'bic')")
        self.n_components = n_components
        self.n_components_ = None if n_components == "bic" else n_components
        self.k_max = check_count(k_max, "k_max", minimum=2)
        self.n_init = check_count(n_init, "n_init")
        self.objective, self.eps, self.reg = objective, float(eps), check_real(reg, "reg")
        self.subsample, self.hessian, self.random_state = check_count(subsample, "subsample"), hessian, random_state
        self.max_iter = check_count(max_iter, "max_iter", minimum=0, maximum=10**6)
        self.log_var_bounds = float(log_var_bounds)
        self.jit = jit
        if not init_margin >= 0:
            raise InputError(f"init_margin must be >= 0 (1/s in normalized units), got {init_margin}")
        self.init_margin = float(init_margin)

    def _config(self) -> dict[str, Any]:
        return dict(n_components=self.n_components, objective=self.objective, eps=self.eps, reg=self.reg,
                    subsample=self.subsample, max_iter=self.max_iter, hessian=self.hessian,
                    random_state=self.random_state, log_var_bounds=self.log_var_bounds, jit=self.jit, k_max=self.k_max, n_init=self.n_init,
                    init_margin=self.init_margin)

    def _state(self) -> dict[str, np.ndarray]:
        m = self.mixture_
        return dict(attractor=self.attractor, priors=m.priors, means=m.means, covariances=m.covariances, A=m.A,
                    cond_cov=self.cond_cov_, scale=np.array(self.scale_))

    def _set_state(self, s: dict[str, np.ndarray]) -> None:
        self.attractor, self.cond_cov_, self.scale_ = s["attractor"], s["cond_cov"], float(s["scale"])
        self.n_components_ = int(s["priors"].shape[0])
        self.mixture_ = LinearMixture(s["priors"], s["means"], s["covariances"], s["A"], np.zeros(s["means"].shape))

    # -- parameter layout: per component [logit, mu (D), Wx (D(D+1)/2), B (D(D+1)/2), S (D(D-1)/2), Wc (D(D+1)/2)]
    def _sizes(self, D: int) -> list[int]:
        t = D * (D + 1) // 2
        return [1, D, t, t, D * (D - 1) // 2, t]

    def _unpack(self, p: Any, D: int) -> list[tuple[Any, ...]]:
        sizes = self._sizes(D)
        n = sum(sizes)
        comps = []
        for k in range(self.n_components_):
            q = p[k * n : (k + 1) * n]
            off = np.cumsum([0, *sizes])
            part = [q[int(off[i]) : int(off[i + 1])] for i in range(len(sizes))]
            Wx = _unpack_tri(part[2], D, strict=False, upper=True, log_diag=True)
            B = _unpack_tri(part[3], D, strict=False, upper=False, log_diag=False)
            S = _unpack_tri(part[4], D, strict=True, upper=False, log_diag=False) if D > 1 else ca.DM.zeros(1, 1)
            A = -(B @ B.T + self.eps * ca.DM.eye(D)) + (S - S.T)
            Wc = _unpack_tri(part[5], D, strict=False, upper=True, log_diag=True)
            comps.append((part[0], part[1], Wx, part[2], A, Wc, part[5]))
        return comps

    def _initial_guess(self, gmm: Any, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Pack an EM fit (normalized units) with the stable ``A_k`` that fit the data best
        given its activations (:func:`stable_regression`), a start inside the stable set."""
        priors, means, covs = gmm.weights_, gmm.means_, gmm.full_covariances_
        D = x.shape[1]
        lin = LinearMixture.from_joint(priors, means, covs)
        A = stable_regression(lin.weights(x), x, v, max(2.0 * self.eps, self.init_margin))
        out = []
        for k in range(self.n_components_):
            sym, skew = 0.5 * (A[k] + A[k].T), 0.5 * (A[k] - A[k].T)
            Bm = np.linalg.cholesky(-sym - self.eps * np.eye(D))  # sym <= -2 eps I: positive definite
            Wx = np.linalg.cholesky(np.linalg.inv(lin.covariances[k])).T
            Svv = covs[k, D:, D:] - covs[k, D:, :D] @ np.linalg.solve(covs[k, :D, :D], covs[k, :D, D:])
            Wc = np.linalg.cholesky(np.linalg.inv(0.5 * (Svv + Svv.T))).T
            out.append(np.r_[np.log(priors[k]), means[k, :D], _pack_tri(Wx, False, True, True), _pack_tri(Bm, False, False, False),
                             _pack_tri(skew, True, False, False), _pack_tri(Wc, False, True, True)])
        return np.concatenate(out)

    def _solver(self, D: int, N: int) -> tuple[Any, Any, np.ndarray, np.ndarray]:
        key = (D, N, self.n_components_, self.objective, self.eps, self.max_iter, self.hessian, self.log_var_bounds, self._use_jit())
        if key not in _SOLVERS:
            _SOLVERS[key] = self._build_solver(D, N, key[-1])
        return _SOLVERS[key]

    def _use_jit(self) -> bool:
        if self.jit == "auto":
            return shutil.which("cc") is not None or shutil.which("gcc") is not None
        return bool(self.jit)

    def _build_solver(self, D: int, N: int, jit: bool) -> tuple[Any, Any, np.ndarray, np.ndarray]:
        """The NLP with the data as parameter (so one solver serves every data set of N
        points): one data point in SX, mapped over the N points (a compact graph)."""
        K = self.n_components_
        n_p = K * sum(self._sizes(D))
        ps, xs, vs = ca.SX.sym("p", n_p), ca.SX.sym("x", D), ca.SX.sym("v", D)
        comps = self._unpack(ps, D)
        logits = ca.vertcat(*[c[0] for c in comps])
        mlog = ca.mmax(logits)
        logpri = logits - (mlog + ca.log(ca.sum1(ca.exp(logits - mlog))))
        diag = np.flatnonzero(np.equal(*_tri_indices(D, upper=True)))
        lx, lj = [], []
        for k, (_, mu, Wx, wx, A, Wc, wc) in enumerate(comps):
            zx = Wx @ (xs - mu)
            lxk = logpri[k] + sum(wx[int(i)] for i in diag) - 0.5 * ca.sumsqr(zx) - 0.5 * D * np.log(2 * np.pi)
            lx.append(lxk)
            if self.objective == "likelihood":
                zc = Wc @ (vs - A @ xs)
                lj.append(lxk + sum(wc[int(i)] for i in diag) - 0.5 * ca.sumsqr(zc) - 0.5 * D * np.log(2 * np.pi))
        lx_v = ca.vertcat(*lx)
        if self.objective == "likelihood":
            lj_v = ca.vertcat(*lj)
            m = ca.mmax(lj_v)
            point = -(m + ca.log(ca.sum1(ca.exp(lj_v - m))))  # joint density, log-sum-exp
        else:
            m = ca.mmax(lx_v)
            h = ca.exp(lx_v - m)
            h = h / ca.sum1(h)
            f = sum(h[k] * (c[4] @ xs) for k, c in enumerate(comps))  # eq. 45 with b_k = -A_k x*
            point = ca.sumsqr(f - vs)
        per_point = ca.Function("point", [ps, xs, vs], [point])
        p = ca.MX.sym("p", n_p)
        data = ca.MX.sym("data", 2 * D * N)
        XV = ca.reshape(data, 2 * D, N)
        J = ca.sum2(per_point.map(N, "serial")(p, XV[:D, :], XV[D:, :])) / N
        lb, ub = np.full(n_p, -np.inf), np.full(n_p, np.inf)
        sizes = self._sizes(D)
        n = sum(sizes)
        off = np.cumsum([0, *sizes])
        for k in range(K):
            for part in (2, 5):  # log-diagonals of the precision factors
                for i in diag:
                    lb[k * n + off[part] + i], ub[k * n + off[part] + i] = -self.log_var_bounds, self.log_var_bounds
        opts: dict[str, Any] = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.max_iter": self.max_iter,
                                "ipopt.tol": 1e-8, "ipopt.hessian_approximation": self.hessian}
        nlp = {"x": p, "p": data, "f": J}
        Jf = ca.Function("J", [p, data], [J])
        if jit:
            try:
                # CasADi writes the generated C file to the working directory: compile inside a
                # private folder of this process (removed at exit), under a lock
                with _JIT_LOCK:
                    cwd = os.getcwd()
                    os.chdir(_jit_dir())
                    try:
                        solver = ca.nlpsol("seds", "ipopt", nlp, {**opts, "jit": True, "compiler": "shell", "jit_cleanup": False,
                                                                   "jit_name": "occtrl_seds",
                                                                   "jit_options": {"flags": ["-O2"], "verbose": False, "cleanup": False}})
                    finally:
                        os.chdir(cwd)
                return solver, Jf, lb, ub
            except Exception as exc:  # no working compiler: interpreted evaluation
                warnings.warn(f"SEDS: JIT compilation failed ({exc}); using the interpreted NLP", ConvergenceWarning, stacklevel=3)
        return ca.nlpsol("seds", "ipopt", nlp, opts), Jf, lb, ub

    def fit(self, demos: Demos | Sequence[Demo], target: np.ndarray | None = None, shift: bool = False) -> SEDS:
        """Warm start by EM, then IPOPT on the chosen objective (see :func:`training_data`
        for the input checks), from ``n_init`` starts; the lowest objective is kept. A solver
        failure warns (:class:`ConvergenceWarning`) and keeps the last iterate, which
        satisfies the constraints by construction."""
        data = training_data(demos, target, subsample=self.subsample, shift=shift)
        if self.n_components == "bic":
            sel = training_data(demos, target, subsample=2, shift=shift)
            self.n_components_, self.bic_ = select_n_components(np.hstack([sel.x, sel.xdot]), self.k_max, random_state=self.random_state)
        D, tgt = data.D, data.target
        norm, s = data.normalized()  # one isotropic scale keeps A's sign structure
        xn, vn = norm.x, norm.xdot  # normalized positions, velocities in 1/s
        data_p = np.vstack([xn.T, vn.T]).ravel(order="F")  # column-major (2D, N)
        seed = 0 if self.random_state is None else int(self.random_state)
        runs = [self._solve(norm, data_p, s, "kbins" if r == 0 else "kmeans++", seed + r) for r in range(self.n_init)]
        popt, J, J0, self.solver_status_, self.n_solver_iter_ = min(runs, key=lambda r: r[1])
        self.objectives_ = np.array([r[1] for r in runs])
        self.objective_, self.objective_init_ = J, J0
        self._from_params(popt, D, s, tgt)
        self._mark_fitted()
        return self

    def _solve(self, norm: Any, data_p: np.ndarray, s: float, init: str, seed: int) -> tuple[np.ndarray, float, float, str, int]:
        """One start: EM warm start (``init``: "kbins" time segments or "kmeans++" with ``seed``)
        projected onto the stable set, then IPOPT. Returns (parameters, objective, initial
        objective, solver status, iterations)."""
        D, K = norm.D, self.n_components_
        gmm = fit_joint_gmm(norm, K, self.reg * (1.0 / s) ** 2, seed, init=init)
        solver, Jf, lb, ub = self._solver(D, norm.x.shape[0])
        p0 = np.clip(self._initial_guess(gmm, norm.x, norm.xdot), lb + 1e-9, ub - 1e-9)
        sol = solver(x0=p0, lbx=lb, ubx=ub, p=data_p)
        stats = solver.stats()
        status, n_iter = str(stats.get("return_status", "")), int(stats.get("iter_count", -1))
        popt = np.asarray(sol["x"]).ravel()
        if not np.all(np.isfinite(popt)):
            warnings.warn(f"SEDS: IPOPT returned non-finite parameters ({status}); keeping the warm start", ConvergenceWarning, stacklevel=3)
            popt = p0
        elif not stats.get("success", False) and status != "Maximum_Iterations_Exceeded":
            warnings.warn(f"SEDS: IPOPT stopped with {status}; keeping its last iterate (stable by construction)", ConvergenceWarning, stacklevel=3)
        return popt, float(Jf(popt, data_p)), float(Jf(p0, data_p)), status, n_iter

    def _from_params(self, popt: np.ndarray, D: int, s: float, tgt: np.ndarray) -> None:
        """Numeric parameters, kept in normalized units (target at 0, lengths over ``s``)."""
        evalf = lambda e: np.asarray(ca.Function("e", [self._psym], [e])(popt))  # noqa: E731
        self._psym = ca.SX.sym("p", popt.size)
        comps = self._unpack(self._psym, D)
        logits = np.array([evalf(c[0]).item() for c in comps])
        pri = np.exp(logits - logits.max())
        pri /= pri.sum()
        mus, covs, As, ccs = [], [], [], []
        for _, mu, Wx, _, A, Wc, _ in comps:
            W = evalf(Wx)
            covs.append(np.linalg.inv(W.T @ W))
            mus.append(evalf(mu).ravel())
            As.append(evalf(A))
            Wcn = evalf(Wc)
            ccs.append(np.linalg.inv(Wcn.T @ Wcn))
        A = np.array(As)
        self.attractor, self.scale_ = tgt, float(s)
        self.cond_cov_ = np.array(ccs)
        self.mixture_ = LinearMixture(pri, np.array(mus), np.array(covs), A, np.zeros((len(As), D)))
        del self._psym

    @property
    def A(self) -> np.ndarray:
        """The stable linear systems ``A_k`` (K, D, D), in 1/s."""
        self._check_fitted()
        return self.mixture_.A

    def joint_gmm(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The fitted GMM on ``[x, xdot]`` in data units: priors (K,), means (K, 2D),
        covariances (K, 2D, 2D)."""
        self._check_fitted()
        pri, mu, cov = self.mixture_.joint(self.cond_cov_)
        D = self.attractor.size
        return pri, mu * self.scale_ + np.r_[self.attractor, np.zeros(D)], cov * self.scale_ * self.scale_

    def _velocity(self, x: np.ndarray) -> np.ndarray:
        return self.scale_ * self.mixture_((x - self.attractor) / self.scale_)

    def _energy(self, x: np.ndarray) -> np.ndarray:
        """The quadratic Lyapunov function of SEDS, ``|x - x*|^2 / s^2`` (normalized units: no
        overflow on data at 1e160)."""
        return (((x - self.attractor) / self.scale_) ** 2).sum(1)
