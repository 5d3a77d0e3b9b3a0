"""Benchmark: HMM and HSMM EM on LASA handwriting data ([x, dx], 4-D), same run, BLAS 1 thread.

1. HMM EM, 50 iterations from the same initial parameters: ours vs hmmlearn's
   ``GaussianHMM(implementation="scaling")`` (equal log-likelihood required), over several
   cases (shapes, numbers of states, covariance types). Goal: ratio <= 0.8.
2. HSMM EM (explicit durations, lognormal, left-right), K = 6, 50 iterations on LASA Snake
   (5 x 1000 samples) vs our HMM EM on the same data. Goal: ratio <= 3.
3. The data-chosen duration cap (``max_duration=None``) against the full cap (the longest
   sequence, 1000 steps): time and the difference of the fitted models.
4. HSMM cost against T: one E-step on Snake resampled to T samples per demo (durations grow
   with T, so the cost grows like T x the duration support, i.e. ~T^2), with our HMM E-step
   (linear in T). This table is in CPU time (``time.process_time``): steadier than wall
   time for these short calls on a shared machine.

Times are medians of ``--repeat`` interleaved runs (ours and the peer alternately).

Usage: ``PYTHONPATH=. python scripts/bench_hmm.py [--repeat N] [--quick]``
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import _bench  # noqa: E402  (pins BLAS threads before numpy)
import numpy as np  # noqa: E402
from hmmlearn.hmm import GaussianHMM  # noqa: E402

import occtrl as oc  # noqa: E402
from occtrl.models import HMM, HSMM  # noqa: E402


def hmm_case(shape: str, K: int, ct: str, repeat: int, n_iter: int = 50) -> tuple:
    seqs = oc.data.lasa(shape)[:5].features(order=1)
    X, lengths = np.vstack(seqs), [len(s) for s in seqs]
    m0 = HMM(K, covariance_type=ct, max_iter=0).fit(seqs)  # k-bins start, shared by both
    init = {"means": m0.means_, "covariances": m0.covariances_, "startprob": m0.startprob_, "transmat": m0.transmat_}

    def ours() -> HMM:
        # reg=0 / covars_prior=0: both run the plain maximum-likelihood M-step
        return HMM(K, covariance_type=ct, init=init, reg=0.0, max_iter=n_iter, tol=0.0).fit(seqs)

    def peer() -> GaussianHMM:
        h = GaussianHMM(K, ct, init_params="", n_iter=n_iter, tol=-np.inf, covars_prior=0.0, implementation="scaling")
        h.startprob_, h.transmat_ = m0.startprob_.copy(), m0.transmat_.copy()
        h.means_, h.covars_ = m0.means_.copy(), m0.covariances_.copy()
        return h.fit(X, lengths)

    a, b = ours(), peer()
    ll_ours, ll_peer = a.score(seqs), b.score(X, lengths)
    rel = abs(ll_ours - ll_peer) / abs(ll_peer)
    t_ours, t_peer = _bench.interleaved(ours, peer, repeat=repeat)
    return (f"HMM EM {shape} K={K} {ct}, {n_iter} it", t_ours, t_peer, f"log-lik {ll_ours:.6f} vs {ll_peer:.6f} (rel {rel:.1e})")


def hsmm_fit(seqs: list[np.ndarray], K: int, n_iter: int, max_duration: int | None = None) -> HSMM:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return HSMM(K, duration="lognormal", max_duration=max_duration, max_iter=n_iter, tol=0.0).fit(seqs)


def hsmm_vs_hmm(repeat: int, K: int = 6, n_iter: int = 50) -> tuple[tuple, HSMM, list[np.ndarray]]:
    seqs = oc.data.lasa("Snake")[:5].features(order=1)
    h = hsmm_fit(seqs, K, n_iter)
    t_hsmm, t_hmm = _bench.interleaved(lambda: hsmm_fit(seqs, K, n_iter), lambda: HMM(K, max_iter=n_iter, tol=0.0).fit(seqs), repeat=repeat)
    row = (f"HSMM EM Snake K={K} lognormal, {n_iter} it (vs our HMM)", t_hsmm, t_hmm,
           f"cap {h.max_duration_} (data rule), log-lik {h.log_likelihood_history_[-1]:.2f}")  # fmt: skip
    return row, h, seqs


def cap_rule(h: HSMM, seqs: list[np.ndarray], repeat: int, K: int = 6, n_iter: int = 50) -> tuple:
    """The data-chosen cap against the full cap (the longest sequence)."""
    full_cap = max(len(s) for s in seqs)
    full = hsmm_fit(seqs, K, n_iter, max_duration=full_cap)
    extent = np.ptp(np.vstack(seqs), axis=0)
    d_means = float(np.max(np.abs(h.means_ - full.means_) / extent))
    d_dur = float(np.max(np.abs(h.expected_durations_ - full.expected_durations_)))
    d_ll = abs(h.log_likelihood_history_[-1] - full.log_likelihood_history_[-1])
    t_rule, t_full = _bench.interleaved(lambda: hsmm_fit(seqs, K, n_iter), lambda: hsmm_fit(seqs, K, n_iter, full_cap), repeat=max(3, repeat // 2))
    note = f"vs cap {full_cap}: means {d_means:.1e} of range, durations {d_dur:.1e} steps, log-lik {d_ll:.1e}"
    return (f"HSMM EM, data cap {h.max_duration_} vs full cap {full_cap}", t_rule, t_full, note)


def cost_vs_T(Ts: list[int], repeat: int, K: int = 6) -> list[tuple]:
    """One E-step (forward-backward + posteriors) of a fitted HSMM and HMM on Snake resampled."""
    rows = []
    for T in Ts:
        seqs = oc.data.lasa("Snake")[:5].resample(T).features(order=1)
        hs = hsmm_fit(seqs, K, 5)
        hm = HMM(K, max_iter=5, tol=0.0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            hm.fit(seqs)
        X, lengths = np.vstack(seqs), [len(s) for s in seqs]
        t_hs, t_hm = _bench.interleaved(lambda: hs._em_e_step(X, lengths), lambda: hm._em_e_step(X, lengths), repeat=repeat, clock=time.process_time)  # noqa: B023
        rows.append((f"E-step, 5 x T = {T} samples (HSMM vs HMM)", t_hs, t_hm, f"cap {hs.max_duration_}, {1e6 * t_hs / (5 * T):.2f} us per sample"))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--quick", action="store_true", help="the Snake K=6 cases only")
    args = ap.parse_args()
    cases = [("Snake", 6, "full")] + ([] if args.quick else [("Snake", 3, "diag"), ("Snake", 10, "full"), ("Angle", 6, "tied"), ("Sshape", 6, "spherical")])
    _bench.table([hmm_case(*c, repeat=args.repeat) for c in cases], "HMM EM vs hmmlearn (scaling), LASA, 5 demos x 1000 samples, [x, dx]; BLAS 1 thread")
    row, h, seqs = hsmm_vs_hmm(args.repeat)
    rows = [row] + ([] if args.quick else [cap_rule(h, seqs, args.repeat)])
    _bench.table(rows, "HSMM EM vs our HMM EM (LASA Snake, 5 x 1000 samples); BLAS 1 thread")
    if not args.quick:
        _bench.table(cost_vs_T([100, 300, 1000, 3000, 10000], args.repeat), "Cost against T: one E-step, HSMM (ours) vs HMM (ours), CPU time")


if __name__ == "__main__":
    main()
