"""Benchmark: HMM / HSMM EM on LASA Snake (first 5 demos, [x, dx], 4-D, 5 x 1000 samples).

- HMM, K = 6 full, 50 EM iterations from the same initial parameters: ours vs hmmlearn's
  ``GaussianHMM(implementation="scaling")`` (same log-likelihood required).
- HSMM (explicit-duration EM), K = 6 full, 50 iterations: ours vs our HMM EM.

Usage: ``PYTHONPATH=. python scripts/bench_hmm.py [--repeat N]``
"""

from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import warnings  # noqa: E402

import _bench  # noqa: E402  (pins BLAS threads before numpy)
import numpy as np  # noqa: E402
from hmmlearn.hmm import GaussianHMM  # noqa: E402

import occtrl as oc  # noqa: E402
from occtrl.models import HMM, HSMM  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()

    seqs = oc.data.lasa("Snake")[:5].features(order=1)
    X, lengths = np.vstack(seqs), [len(s) for s in seqs]
    K, n_iter = 6, 50
    m0 = HMM(K, max_iter=0).fit(seqs)  # k-bins start, shared by both
    init = {"means": m0.means_, "covariances": m0.covariances_, "startprob": m0.startprob_, "transmat": m0.transmat_}

    def ours() -> HMM:
        # reg=0 / covars_prior=0: both run the plain maximum-likelihood M-step
        return HMM(K, init=init, reg=0.0, max_iter=n_iter, tol=0.0).fit(seqs)

    def peer() -> GaussianHMM:
        h = GaussianHMM(K, "full", init_params="", n_iter=n_iter, tol=-np.inf, covars_prior=0.0, implementation="scaling")
        h.startprob_, h.transmat_ = m0.startprob_.copy(), m0.transmat_.copy()
        h.means_, h.covars_ = m0.means_.copy(), m0.covariances_.copy()
        return h.fit(X, lengths)

    a, b = ours(), peer()
    ll_ours, ll_peer = a.score(seqs), b.score(X, lengths)
    rel = abs(ll_ours - ll_peer) / abs(ll_peer)
    t_ours, t_peer = _bench.interleaved(ours, peer, repeat=args.repeat)

    def hsmm() -> HSMM:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return HSMM(K, duration="lognormal", max_iter=n_iter, tol=0.0).fit(seqs)

    h = hsmm()
    t_hsmm, t_ours2 = _bench.interleaved(hsmm, ours, repeat=args.repeat)
    _bench.table(
        [
            (f"HMM EM K={K} full, {n_iter} it (vs hmmlearn)", t_ours, t_peer, f"log-lik {ll_ours:.6f} vs {ll_peer:.6f} (rel {rel:.1e})"),
            (f"HSMM EM K={K} lognormal, {n_iter} it (vs our HMM)", t_hsmm, t_ours2, f"max_duration={h.max_duration_}, "
             f"log-lik {h.log_likelihood_history_[-1]:.2f}"),
        ],
        "LASA Snake, 5 demos x 1000 samples, [x, dx] (4-D); BLAS 1 thread",
    )


if __name__ == "__main__":
    main()
