"""LASA benchmark of the autonomous dynamical systems (GMR-DS, SEDS, CLF-DM, diffeomorphic).

Usage::

    python scripts/bench_lasa_ds.py                         # 26 + 4 shapes, 4 methods, 2 processes
    python scripts/bench_lasa_ds.py --shapes Angle,Snake --methods seds,clf_dm
    python scripts/bench_lasa_ds.py --dask                  # same sweep on a local Dask cluster

Prints per-metric tables (per shape and mean; the multi-model shapes apart), the comparison
with the MATLAB SEDS numbers quoted in the issue, and the wall time. ``--json`` writes all
results.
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

#: MATLAB SEDS on the test split (numbers quoted in the issue).
MATLAB_SEDS = {"mean_rmse": 6.34, "mean_cos": 0.099, "mean_dtw": 3954.0,
               "Angle": 9.24, "CShape": 7.51, "GShape": 4.33, "Sine": 2.62, "Snake": 5.02}


def summary(results: list[dict], methods: list[str]) -> str:
    single = set(single_pattern_names())
    lines = ["\nsummary over the single-pattern shapes (MATLAB SEDS: mean RMSE 6.34, cos 0.099, DTW 3954)"]
    lines.append(f"{'method':10s} {'RMSE':>7s} {'cos':>7s} {'DTW':>7s} {'SEA':>7s} {'conv':>7s} {'all conv':>9s} {'fit s':>7s}")
    for m in methods:
        rs = [r for r in results if r["method"] == m and r["shape"] in single and "error" not in r]
        if not rs:
            continue
        mean = lambda k: float(np.mean([r[k] for r in rs]))  # noqa: E731
        n_full = sum(r["conv"] == 1.0 and r["conv_demo"] == 1.0 for r in rs)
        lines.append(f"{METHODS[m][2]:10s} {mean('rmse'):7.2f} {mean('cos'):7.3f} {mean('dtw'):7.0f} {mean('sea'):7.0f} "
                     f"{mean('conv'):7.3f} {n_full:4d}/{len(rs):<4d} {mean('fit_s'):7.2f}")
    five = ["Angle", "CShape", "GShape", "Sine", "Snake"]
    by = {(r["shape"], r["method"]): r for r in results if "error" not in r}
    lines.append("\nAngle/CShape/GShape/Sine/Snake velocity RMSE (MATLAB SEDS 9.24/7.51/4.33/2.62/5.02), converged of 55 rollouts")
    for m in methods:
        vals = [by.get((s, m)) for s in five]
        if all(v is not None for v in vals):
            rm = "/".join(f"{v['rmse']:.2f}" for v in vals)
            cv = "/".join(str(v["n_conv"] + int(round(7 * v["conv_demo"]))) for v in vals)
            lines.append(f"{METHODS[m][2]:10s} {rm}   converged {cv}")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--shapes", default="", help="comma-separated LASA shapes (default: all 30)")
    ap.add_argument("--methods", default=",".join(DEFAULT_METHODS), help=f"comma-separated, from {sorted(METHODS)}")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--dask", action="store_true", help="run on a dask.distributed LocalCluster's executor")
    ap.add_argument("--horizon", type=float, default=30.0, help="convergence rollouts: multiples of the demo length")
    ap.add_argument("--json", default="", help="write all results to this file")
    args = ap.parse_args()
    shapes = [s for s in args.shapes.split(",") if s] or single_pattern_names() + multi_model_names()
    methods = [m for m in args.methods.split(",") if m]
    t0 = time.perf_counter()
    if args.dask:
        from dask.distributed import Client, LocalCluster

        with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True) as cluster, Client(cluster) as client:
            results = run_benchmark(shapes, methods, executor=client.get_executor(), horizon=args.horizon)
    else:
        results = run_benchmark(shapes, methods, max_workers=args.workers, horizon=args.horizon)
    wall = time.perf_counter() - t0
    print(format_tables(results, methods))
    print(summary(results, methods))
    print(f"\nwall time: {wall:.1f} s for {len(shapes)} shapes x {len(methods)} methods on {args.workers} workers")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
