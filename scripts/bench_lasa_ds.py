"""LASA benchmark of the autonomous dynamical systems (GMR-DS, SEDS, CLF-DM, diffeomorphic).

Usage::

    python scripts/bench_lasa_ds.py                         # 26 + 4 shapes, 4 methods, 2 processes
    python scripts/bench_lasa_ds.py --shapes Angle,Snake --methods seds,clf_dm
    python scripts/bench_lasa_ds.py --dask                  # same sweep on a local Dask cluster

Prints per-metric tables (per shape and mean; the multi-model shapes apart), a summary, the
comparison of our SEDS with MATLAB SEDS's published per-shape statistics, and the wall time.
``--json`` writes all results.

The published statistics are ds-opt's ``results/seds_stats_all.mat`` (Figueroa & Billard;
``evaluation-scripts/evaluate_SEDS.m``): per shape, the mean over 10 repetitions of the test
velocity RMSE, the cosine error e-dot and the DTWD, and the median K chosen by the BIC elbow;
their means over the 26 shapes are the 6.34 mm/s, 0.099 and 3954 quoted in the issues. Ours
are computed with the same protocol (``rmse_pub``, ``cos_pub``, ``dtw_pub``, see
:mod:`occtrl.ds.benchmark`), one run per shape.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _bench  # noqa: E402,F401  (pins BLAS threads before numpy)

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import numpy as np  # noqa: E402

from occtrl.data import multi_model_names  # noqa: E402
from occtrl.ds.benchmark import DEFAULT_METHODS, METHODS, format_tables, run_benchmark, single_pattern_names  # noqa: E402

#: MATLAB SEDS on the LASA test demos (ds-opt results/seds_stats_all.mat): (RMSE mm/s, e-dot, DTWD mm, median K).
PUBLISHED_SEDS = {
    "Angle": (9.239, 0.0275, 1171.2, 5), "BendedLine": (8.248, 0.2757, 10278.5, 10), "CShape": (7.514, 0.1039, 19539.9, 6),
    "DoubleBendedLine": (2.964, 0.1491, 7120.2, 5), "GShape": (4.325, 0.0550, 3363.7, 6), "heee": (6.012, 0.0713, 5972.2, 5),
    "JShape": (5.059, 0.1110, 818.7, 5), "JShape_2": (13.941, 0.1038, 4853.9, 13), "Khamesh": (5.336, 0.0799, 595.0, 5),
    "Leaf_1": (5.810, 0.2155, 7767.9, 5), "Leaf_2": (3.354, 0.0983, 6025.1, 6), "Line": (14.410, 0.0783, 244.0, 3),
    "LShape": (7.073, 0.0600, 624.3, 4), "NShape": (9.595, 0.1166, 4620.7, 6), "PShape": (3.621, 0.0393, 1900.4, 5),
    "RShape": (4.842, 0.1005, 935.0, 5), "Saeghe": (5.389, 0.1922, 1704.6, 5), "Sharpc": (7.289, 0.0690, 2358.6, 4),
    "Sine": (2.616, 0.0306, 508.1, 5), "Snake": (5.020, 0.1436, 4504.9, 4), "Spoon": (2.519, 0.0254, 485.7, 5),
    "Sshape": (7.815, 0.1022, 5392.2, 4), "Trapezoid": (4.430, 0.0425, 863.7, 7), "Worm": (2.185, 0.0346, 396.4, 5),
    "WShape": (5.647, 0.1115, 1716.1, 6), "Zshape": (10.695, 0.1415, 9044.3, 6),
}


def summary(results: list[dict], methods: list[str]) -> str:
    single = set(single_pattern_names())
    lines = ["\nsummary over the single-pattern shapes that ran (settled: inside 1 mm and slower than 1 mm/s at the end, no freezing)"]
    lines.append(f"{'method':10s} {'RMSE':>7s} {'cos':>7s} {'DTW ours':>9s} {'DTWD pub':>9s} {'SEA':>7s} {'settled':>8s} "
                 f"{'all settled':>12s} {'fit s':>7s}")
    for m in methods:
        rs = [r for r in results if r["method"] == m and r["shape"] in single and "error" not in r]
        if not rs:
            continue
        mean = lambda k: float(np.mean([r[k] for r in rs]))  # noqa: E731
        n_full = sum(r["conv"] == 1.0 and r["conv_demo"] == 1.0 for r in rs)
        lines.append(f"{METHODS[m][2]:10s} {mean('rmse'):7.2f} {mean('cos'):7.3f} {mean('dtw'):9.0f} {mean('dtw_pub'):9.0f} "
                     f"{mean('sea'):7.0f} {mean('conv'):8.3f} {n_full:5d}/{len(rs):<6d} {mean('fit_s'):7.2f}")
    return "\n".join(lines)


def published_comparison(results: list[dict], method: str = "seds") -> str:
    """Our SEDS against MATLAB SEDS per shape, same protocol (test RMSE, e-dot, DTWD; K)."""
    by = {r["shape"]: r for r in results if r["method"] == method and "error" not in r and r["shape"] in PUBLISHED_SEDS}
    if not by:
        return ""
    lines = [f"\n{METHODS[method][2]} (ours, one run) against MATLAB SEDS (published, mean of 10 runs), ds-opt protocol"]
    lines.append(f"{'shape':17s} {'K':>3s} {'pub':>4s} {'RMSE':>7s} {'pub':>7s} {'ratio':>6s} {'e-dot':>7s} {'pub':>7s} "
                 f"{'DTWD':>8s} {'pub':>8s} {'ratio':>6s}")
    ratios = []
    for s, r in by.items():
        pr, pe, pd, pk = PUBLISHED_SEDS[s]
        ratios.append((r["rmse_pub"] / pr, r["cos_pub"] / pe, r["dtw_pub"] / pd))
        lines.append(f"{s:17s} {r['K']:3d} {pk:4d} {r['rmse_pub']:7.2f} {pr:7.2f} {ratios[-1][0]:6.2f} {r['cos_pub']:7.3f} {pe:7.3f} "
                     f"{r['dtw_pub']:8.0f} {pd:8.0f} {ratios[-1][2]:6.2f}")
    mean = lambda k: float(np.mean([r[k] for r in by.values()]))  # noqa: E731
    pub = np.mean([PUBLISHED_SEDS[s] for s in by], axis=0)
    lines.append(f"{'mean':17s} {'':3s} {'':4s} {mean('rmse_pub'):7.2f} {pub[0]:7.2f} {mean('rmse_pub') / pub[0]:6.2f} "
                 f"{mean('cos_pub'):7.3f} {pub[1]:7.3f} {mean('dtw_pub'):8.0f} {pub[2]:8.0f} {mean('dtw_pub') / pub[2]:6.2f}")
    rr = np.array(ratios)
    lines.append(f"shapes where ours is at least as accurate: RMSE {int((rr[:, 0] <= 1).sum())}/{len(rr)}, "
                 f"e-dot {int((rr[:, 1] <= 1).sum())}/{len(rr)}, DTWD {int((rr[:, 2] <= 1).sum())}/{len(rr)}; "
                 f"K equal to the published median on {sum(by[s]['K'] == PUBLISHED_SEDS[s][3] for s in by)}/{len(by)}")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--shapes", default="", help="comma-separated LASA shapes (default: all 30)")
    ap.add_argument("--methods", default=",".join(DEFAULT_METHODS), help=f"comma-separated, from {sorted(METHODS)}")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--dask", action="store_true", help="run on a dask.distributed LocalCluster's executor (loopback only)")
    ap.add_argument("--horizon", type=float, default=30.0, help="settling rollouts: multiples of the demo length")
    ap.add_argument("--json", default="", help="write all results to this file")
    args = ap.parse_args()
    shapes = [s for s in args.shapes.split(",") if s] or single_pattern_names() + multi_model_names()
    methods = [m for m in args.methods.split(",") if m]
    t0 = time.perf_counter()
    if args.dask:
        from dask.distributed import Client, LocalCluster

        with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                          dashboard_address=None) as cluster, Client(cluster) as client:
            results = run_benchmark(shapes, methods, executor=client.get_executor(), horizon=args.horizon)
    else:
        results = run_benchmark(shapes, methods, max_workers=args.workers, horizon=args.horizon)
    wall = time.perf_counter() - t0
    print(format_tables(results, methods))
    print(summary(results, methods))
    print(published_comparison(results))
    print(f"\nwall time: {wall:.1f} s for {len(shapes)} shapes x {len(methods)} methods on {args.workers} workers")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
