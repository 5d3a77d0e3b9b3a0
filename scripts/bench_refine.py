"""Reward-weighted optimizers on the dmpbbo via-point task: learning curves over 10 seeds.

    python scripts/bench_refine.py [--updates 50] [--seeds 10] [--out results/bench_refine]

Prints, per method, the median final cost of the mean and the rollouts needed to bring the
median cost of the mean to 1.1 x 0.0522 (issue 9's threshold: pycma's median final cost
after 500 rollouts, measured on dmpbbo's current task, J* = 0.026732), with the ratio of
rollouts against pycma's CMA-ES in the same run; writes a learning-curve figure.
``--gating 2018`` runs dmpbbo's earlier task (J* = 0.026262) instead.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _bench  # noqa: E402,F401  (pins BLAS threads)
import numpy as np  # noqa: E402

from occtrl.refine import ViapointTask  # noqa: E402
from occtrl.refine.benchmark import learning_curves, rollouts_to_reach  # noqa: E402
from problems.viapoint_rl import plot_curves  # noqa: E402

THRESHOLD = 1.1 * 0.0522


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--updates", type=int, default=50)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--out", default="results/bench_refine")
    ap.add_argument("--gating", choices=["current", "2018"], default="current", help="dmpbbo's gating: current (for_gating) or 2018")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    _, jstar = ViapointTask(1, gating=args.gating).optimum()
    print(f"exact optimum of the 1-D task ({args.gating} gating, convex solve): J* = {jstar:.6f}")
    for n_dims in (1, 2):
        curves = learning_curves(n_dims, seeds=args.seeds, n_updates=args.updates, gating=args.gating)
        peer = curves["CMA-ES (pycma)"]
        peer_hit = rollouts_to_reach(peer["rollouts"], peer["costs"], THRESHOLD)
        print(f"\n{n_dims}-D via-point task, {args.seeds} seeds, {args.updates * 10} rollouts")
        print(f"{'method':32s} {'final median':>13s} {'[q25, q75]':>20s} {'rollouts to 1.1x0.0522':>24s} {'ratio vs pycma':>15s}")
        for name, c in curves.items():
            final = c["costs"][:, -1]
            hit = rollouts_to_reach(c["rollouts"], c["costs"], THRESHOLD)
            ratio = f"{hit / peer_hit:.2f}" if hit and peer_hit else "-"
            q = np.percentile(final, [25, 75])
            print(f"{name:32s} {np.median(final):13.4f} [{q[0]:8.4f}, {q[1]:8.4f}] {str(hit):>24s} {ratio:>15s}")
        plot_curves(curves, out / f"learning_curves_{n_dims}d.png", f"{n_dims}-D via-point task", THRESHOLD if n_dims == 1 else None)
    print(f"\nfigures in {out}/")


if __name__ == "__main__":
    main()
