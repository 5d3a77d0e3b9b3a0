"""Benchmark: HMM and HSMM EM on LASA handwriting data, same run, BLAS 1 thread.

1. HMM EM from the same initial parameters (k-bins, given to both), the same number of
   iterations (tol off) and the plain maximum-likelihood M-step (``reg=0``,
   ``covars_prior=0``): ours vs hmmlearn's ``GaussianHMM(implementation="scaling")``, with
   both final log-likelihoods. First the issue's case (Snake, 5 x 1000 samples of
   ``[x, dx]``, K = 6 full), then the grid: covariance types full / diag / spherical,
   K in {3, 6, 10}, data 5 x 200 (resampled), 5 x 1000 and 20 x 1000 (demos of Snake,
   Sshape and Angle), dimensions 2 (``x``) and 6 (``[x, dx, ddx]``). Goal: ratio <= 0.8.
2. HSMM EM (explicit durations, lognormal, left-right), K = 6, 50 iterations on LASA Snake
   (5 x 1000 samples) vs our HMM EM on the same data (goal: ratio <= 3), then Snake with
   K = 3 and 10, and Sshape and Angle with K = 6.
3. The data-chosen duration cap (``max_duration=None``) against the full cap (the longest
   sequence, 1000 steps): time and the difference of the fitted models.
4. HSMM cost against T: one E-step on Snake resampled to T samples per demo (durations grow
   with T, so the cost grows like T x the duration support, i.e. ~T^2), with our HMM E-step
   (linear in T).

Times are medians of ``--repeat`` interleaved runs (ours and the peer alternately), in CPU
time of this process (``time.process_time``; BLAS runs on one thread, so it equals the wall
time of an idle machine and is steadier than it on a shared one), or wall time with
``--wall``.

Usage: ``PYTHONPATH=. python scripts/bench_hmm.py [--repeat N] [--n-iter N] [--quick] [--wall] [--hsmm]``
"""

from __future__ import annotations

import argparse
import itertools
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

CLOCK = time.process_time  # --wall: time.perf_counter
TYPES = ("full", "diag", "spherical")
N_STATES = (3, 6, 10)
SIZES = ((5, 200), (5, 1000), (20, 1000))  # demos x samples per demo
ORDERS = {2: 0, 4: 1, 6: 2}  # dimension -> derivative order of [x, dx, ...] (LASA is planar)
GOAL = 0.8


def lasa_sequences(n_demos: int, T: int, D: int) -> list[np.ndarray]:
    """``n_demos`` LASA demos (Snake, then Sshape, then Angle; 7 each) on T samples, D features."""
    demos = [d for shape in ("Snake", "Sshape", "Angle") for d in oc.data.lasa(shape)][:n_demos]
    return [(d if d.T == T else d.resample(T)).features(ORDERS[D]) for d in demos]


def hmm_case(seqs: list[np.ndarray], K: int, ct: str, repeat: int, n_iter: int, label: str) -> tuple:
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

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # degenerate-data notes of either library
        a, b = ours(), peer()
        ll_ours, ll_peer = a.score(seqs), b.score(X, lengths)
        t_ours, t_peer = _bench.interleaved(ours, peer, repeat=repeat, clock=CLOCK)
    rel = abs(ll_ours - ll_peer) / abs(ll_peer)
    return (label, t_ours, t_peer, f"log-lik {ll_ours:.8g} vs {ll_peer:.8g} (rel {rel:.1e})")


def hmm_grid(repeat: int, n_iter: int, quick: bool) -> list[tuple]:
    """The issue's case, then every (type, K, size, D) of the grid (a corner of it with --quick)."""
    rows = [hmm_case(oc.data.lasa("Snake")[:5].features(order=1), 6, "full", repeat, n_iter, "Snake K=6 full D=4 5x1000 (issue)")]
    grid = itertools.product(TYPES, N_STATES, SIZES, (2, 6))
    if quick:
        grid = itertools.product(TYPES, (3, 10), ((5, 200), (20, 1000)), (2,))
    for ct, K, (M, T), D in grid:
        rows.append(hmm_case(lasa_sequences(M, T, D), K, ct, repeat, n_iter, f"{ct} K={K} D={D} {M}x{T}"))
    return rows


def summary(rows: list[tuple]) -> None:
    ratios = [ours / peer for _, ours, peer, _ in rows]
    over = [(r[0], q) for r, q in zip(rows, ratios) if q > GOAL]
    print(f"{sum(q <= GOAL for q in ratios)} of {len(rows)} cases at ratio <= {GOAL}; median ratio {np.median(ratios):.2f}, worst {max(ratios):.2f}")
    for name, q in over:
        print(f"  above {GOAL}: {name} ({q:.2f})")


def hsmm_fit(seqs: list[np.ndarray], K: int, n_iter: int, max_duration: int | None = None) -> HSMM:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return HSMM(K, duration="lognormal", max_duration=max_duration, max_iter=n_iter, tol=0.0).fit(seqs)


HSMM_CASES = (("Snake", 6), ("Snake", 3), ("Snake", 10), ("Sshape", 6), ("Angle", 6))  # the case first


def hsmm_vs_hmm(repeat: int, shape: str = "Snake", K: int = 6, n_iter: int = 50) -> tuple[tuple, HSMM, list[np.ndarray]]:
    seqs = oc.data.lasa(shape)[:5].features(order=1)
    h = hsmm_fit(seqs, K, n_iter)

    def hmm() -> HMM:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return HMM(K, max_iter=n_iter, tol=0.0).fit(seqs)

    t_hsmm, t_hmm = _bench.interleaved(lambda: hsmm_fit(seqs, K, n_iter), hmm, repeat=repeat, clock=CLOCK)
    row = (f"HSMM EM {shape} K={K} lognormal, {n_iter} it (vs our HMM)", t_hsmm, t_hmm,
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
    t_rule, t_full = _bench.interleaved(lambda: hsmm_fit(seqs, K, n_iter), lambda: hsmm_fit(seqs, K, n_iter, full_cap), repeat=max(3, repeat // 2), clock=CLOCK)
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
        t_hs, t_hm = _bench.interleaved(lambda: hs._em_e_step(X, lengths), lambda: hm._em_e_step(X, lengths), repeat=repeat, clock=CLOCK)  # noqa: B023
        rows.append((f"E-step, 5 x T = {T} samples (HSMM vs HMM)", t_hs, t_hm, f"cap {hs.max_duration_}, {1e6 * t_hs / (5 * T):.2f} us per sample"))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--n-iter", type=int, default=50, help="EM iterations of the HMM grid")
    ap.add_argument("--quick", action="store_true", help="a corner of the HMM grid, the HSMM vs HMM row only")
    ap.add_argument("--wall", action="store_true", help="wall time instead of this process's CPU time")
    ap.add_argument("--hsmm", action="store_true", help="only the HSMM tables (every case of HSMM_CASES, the cap rule)")
    args = ap.parse_args()
    global CLOCK
    CLOCK = time.perf_counter if args.wall else time.process_time
    clock = "wall time" if args.wall else "CPU time"
    if not args.hsmm:
        rows = hmm_grid(args.repeat, args.n_iter, args.quick)
        _bench.table(rows, f"HMM EM vs hmmlearn (scaling), LASA, same init, {args.n_iter} it, {clock}, BLAS 1 thread")
        summary(rows)
    cases = HSMM_CASES[:1] if args.quick else HSMM_CASES
    results = [hsmm_vs_hmm(args.repeat, shape, K) for shape, K in cases]
    rows = [r[0] for r in results] + ([] if args.quick else [cap_rule(results[0][1], results[0][2], args.repeat)])
    _bench.table(rows, f"HSMM EM vs our HMM EM (LASA, 5 x 1000 samples of [x, dx]), {clock}, BLAS 1 thread")
    if args.hsmm:
        return
    if not args.quick:
        _bench.table(cost_vs_T([100, 300, 1000, 3000, 10000], args.repeat), f"Cost against T: one E-step, HSMM (ours) vs HMM (ours), {clock}")


if __name__ == "__main__":
    main()
