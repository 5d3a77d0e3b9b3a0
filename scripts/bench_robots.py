"""Benchmark: loading a robot (kinematic model from URDF + SRDF pose + common frames,
uncached) against Pinocchio's bare ``buildModelFromUrdf`` of the same file.

The ratio is occtrl's overhead over the parse itself (reference pose, standing height).
Medians of interleaved repeats, BLAS on one thread.

Run: ``PYTHONPATH=$PWD python scripts/bench_robots.py [--repeat 5]``
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import argparse  # noqa: E402

import _bench  # noqa: E402  (pins BLAS threads before numpy)
import pinocchio as pin  # noqa: E402

import occtrl as oc  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    rows = []
    for name in ("talos", "g1", "icub", "romeo", "simple_humanoid", "panda"):
        spec = oc.robots.SPECS[name]
        urdf = str(oc.robots.robots_dir() / spec.urdf)
        root = [pin.JointModelFreeFlyer()] if spec.floating_base else []

        def ours() -> None:
            oc.robots.registry._load_model.cache_clear()
            oc.robots.load(name)

        def peer() -> None:
            pin.buildModelFromUrdf(urdf, *root)

        t_ours, t_peer = _bench.interleaved(ours, peer, repeat=args.repeat)
        rows.append((f"load {name} (uncached)", t_ours, t_peer, "peer: pin.buildModelFromUrdf"))
    _bench.table(rows, "robot loading")


if __name__ == "__main__":
    main()
