"""Where the main job's time goes, stage by stage (median of fresh processes).

    python scripts/profile_main_job.py [--repeats 5] [--problem hsmm_lqt_talos]

Each repeat runs ``python -m occtrl run PROBLEM --out TMP`` in a new process (BLAS on one
thread, Agg backend) and reads the stage times the problem writes (``metrics.json`` ->
``times_s``) and the run's wall and CPU time (``run.json``); the start-up (interpreter,
``occtrl``, the problem module and what it imports) is the process's wall time minus the
run's, and a separate process times the imports alone. Prints a table (median, share of
the process wall time) and the machine's load before and after, since timings on a shared
machine move with it: compare stages within one run of this script.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT)}


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def one_run(problem: str) -> dict[str, float]:
    """Stage times (s) of one fresh ``occtrl run``."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        c0, t0 = _children_cpu(), time.time()
        subprocess.run([sys.executable, "-m", "occtrl", "run", problem, "--out", str(out)], env=ENV, cwd=ROOT, check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=600)
        t1, cpu = time.time(), _children_cpu() - c0
        run = json.loads((out / "run.json").read_text())
        stages = json.loads((out / "metrics.json").read_text()).get("times_s", {})
    row = {"process wall": t1 - t0, "process CPU": cpu, "start-up: interpreter, imports, options": run["started"] - t0}
    row.update({f"stage {k.removesuffix('_s')}": v for k, v in stages.items()})
    row["run, outside the stages (metrics, folder)"] = (run["finished"] - run["started"]) - sum(stages.values())
    row["exit: moving the folder, interpreter shutdown"] = t1 - run["finished"]
    return row


def imports_alone(problem: str) -> float:
    code = ("import time; t = time.perf_counter(); import occtrl.cli; from occtrl import catalog; "
            f"catalog.get({problem!r}).module; print(time.perf_counter() - t)")
    p = subprocess.run([sys.executable, "-c", code], env=ENV, cwd=ROOT, capture_output=True, text=True, check=True, timeout=300)
    return float(p.stdout.strip())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--problem", default="hsmm_lqt_talos")
    args = ap.parse_args()
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    load0 = os.getloadavg()
    rows = [one_run(args.problem) for _ in range(args.repeats)]
    imports = statistics.median(imports_alone(args.problem) for _ in range(args.repeats))
    load1 = os.getloadavg()
    med = {k: statistics.median(r[k] for r in rows) for k in rows[0]}
    wall = med["process wall"]
    print(f"{args.problem}: median of {args.repeats} fresh processes; {platform.machine()}, {cpus} usable CPUs, "
          f"load average {load0[0]:.2f} before, {load1[0]:.2f} after")
    print("| stage | median [s] | share of wall |\n|---|---|---|")
    for k, v in med.items():
        share = "" if k in ("process wall", "process CPU") else f"{100 * v / wall:.0f} %"
        print(f"| {k} | {v:.2f} | {share} |")
    print(f"| (imports alone, in a separate process) | {imports:.2f} | {100 * imports / wall:.0f} % |")


if __name__ == "__main__":
    main()
