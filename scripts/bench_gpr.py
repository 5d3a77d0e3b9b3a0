"""GPR benchmark: fit with hyperparameter optimisation on 500 points, occtrl vs scikit-learn.

Same data, same kernel family (Constant * RBF + noise), same initial hyperparameters and
number of restarts, in the same run with BLAS pinned to one thread. Prints times and the
log marginal likelihood each reaches.

Run: ``PYTHONPATH=$PWD python scripts/bench_gpr.py``
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _bench  # noqa: E402,F401  (pins BLAS threads before numpy)

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import warnings  # noqa: E402

import numpy as np  # noqa: E402
from sklearn.gaussian_process import GaussianProcessRegressor  # noqa: E402
from sklearn.gaussian_process import kernels as skk  # noqa: E402

from occtrl.models import GPR  # noqa: E402
from occtrl.models.kernels import RBF, Constant, Periodic  # noqa: E402


def data(n: int = 500, outputs: int = 1, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Noisy smooth functions of time on [0, 10] (n, 1) -> (n, outputs)."""
    rng = np.random.default_rng(seed)
    X = np.sort(rng.uniform(0.0, 10.0, n))[:, None]
    f = [np.sin(1.3 * X[:, 0]) + 0.5 * np.cos(0.4 * X[:, 0] + o) for o in range(outputs)]
    Y = np.stack(f, axis=1) + 0.1 * rng.standard_normal((n, outputs))
    return X, Y


def case(name: str, ours_kernel, sk_kernel, X, Y, restarts: int, repeat: int) -> tuple:
    def ours() -> GPR:
        return GPR(ours_kernel, noise=1.0, n_restarts=restarts, random_state=0).fit(X, Y)

    def peer() -> GaussianProcessRegressor:
        k = sk_kernel + skk.WhiteKernel(1.0, (1e-10, 1e5))
        return GaussianProcessRegressor(k, alpha=1e-10, n_restarts_optimizer=restarts, random_state=0).fit(X, Y)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t_ours = _bench.timeit(ours, repeat=repeat)
        t_peer = _bench.timeit(peer, repeat=repeat)
        lml_ours = ours().log_marginal_likelihood_value_
        lml_peer = peer().log_marginal_likelihood_value_
    note = f"lml ours {lml_ours:.4f} peer {lml_peer:.4f} (diff {lml_ours - lml_peer:+.2e})"
    return (name, t_ours, t_peer, note)


def main() -> None:
    X, Y = data()
    X2, Y2 = data(outputs=3)
    rows = [
        case("C*RBF+noise, N=500, 1 output", Constant(1.0) * RBF(1.0), skk.ConstantKernel(1.0) * skk.RBF(1.0), X, Y, 0, 5),
        case("C*RBF+noise, N=500, 1 output, 2 restarts", Constant(1.0) * RBF(1.0), skk.ConstantKernel(1.0) * skk.RBF(1.0), X, Y, 2, 3),
        case("C*RBF+noise, N=500, 3 outputs", Constant(1.0) * RBF(1.0), skk.ConstantKernel(1.0) * skk.RBF(1.0), X2, Y2, 0, 5),
        case(
            "C*Periodic*RBF+noise, N=500, 1 output",
            Constant(1.0) * Periodic(1.0, 5.0) * RBF(5.0),
            skk.ConstantKernel(1.0) * skk.ExpSineSquared(1.0, 5.0) * skk.RBF(5.0),
            X, Y, 0, 3,
        ),
    ]
    _bench.table(rows, "GPR fit with hyperparameter optimisation (occtrl vs scikit-learn GaussianProcessRegressor)")


if __name__ == "__main__":
    main()
