"""Benchmark: GMM EM and GMR against scikit-learn and the gmr package (same data, same run).

LASA Snake, first 5 demos, data [t, x1, x2] (5000 points):

- GMM, K = 6, full covariances, 100 EM iterations from the same initial parameters:
  ``occtrl.models.GMM`` vs ``sklearn.mixture.GaussianMixture`` (goal: ratio <= 1.0, equal
  log-likelihood);
- GMR, 1000 time queries -> [x1, x2] with full output covariances (eq. 14-19) vs
  ``gmr.GMM.predict`` (means only; goal: ratio <= 0.5).

Run: ``PYTHONPATH=. python scripts/bench_gmm.py``.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's occtrl
import _bench  # noqa: E402  (pins BLAS threads before numpy loads)
import numpy as np  # noqa: E402
from _bench import interleaved  # noqa: E402

import occtrl as oc  # noqa: E402
from occtrl.models import GMM  # noqa: E402


def main() -> None:
    import gmr as gmr_pkg
    from sklearn.mixture import GaussianMixture

    demos = oc.data.lasa("Snake")[:5]
    X = demos.stacked(order=0, time=True)  # (5000, 3): [t, x1, x2]
    K, n_iter = 6, 100
    init = GMM(K, init="kbins", max_iter=0).fit(X, lengths=[d.T for d in demos])
    params = {"means": init.means_, "weights": init.weights_, "covariances": init.covariances_}

    ours = GMM(K, "full", init=params, max_iter=n_iter, tol=0.0)
    peer = GaussianMixture(
        K, covariance_type="full", reg_covar=1e-6, max_iter=n_iter, tol=1e-300,
        weights_init=init.weights_, means_init=init.means_, precisions_init=np.linalg.inv(init.covariances_),
    )

    def fit_peer() -> None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # sklearn's ConvergenceWarning at max_iter
            peer.fit(X)

    t_ours, t_peer = interleaved(lambda: ours.fit(X), fit_peer, repeat=7)
    ll_ours, ll_peer = ours.score(X), peer.score(X) * X.shape[0]
    rel = abs(ll_ours - ll_peer) / abs(ll_peer)
    rows = [(f"GMM EM K={K} full, N={X.shape[0]}, {n_iter} it", t_ours, t_peer,
             f"log-lik {ll_ours:.6f} vs {ll_peer:.6f} (rel. diff {rel:.1e})")]

    q = np.linspace(X[:, 0].min(), X[:, 0].max(), 1000)
    g = gmr_pkg.GMM(n_components=K, priors=ours.weights_, means=ours.means_, covariances=ours.covariances_)
    idx = np.array([0])
    t_gmr, t_gmr_peer = interleaved(lambda: ours.regress(q, [0], [1, 2]), lambda: g.predict(idx, q[:, None]), repeat=31, number=5)
    m_ours, _ = ours.regress(q, [0], [1, 2])
    err = np.abs(m_ours - g.predict(idx, q[:, None])).max()
    rows.append(("GMR 1000 queries t -> (x1, x2), full cov", t_gmr, t_gmr_peer,
                 f"peer: means only; max |mean diff| {err:.1e} mm"))
    _bench.table(rows, "occtrl GMM/GMR vs scikit-learn / gmr (LASA Snake, 5 demos, BLAS 1 thread)")


if __name__ == "__main__":
    main()
