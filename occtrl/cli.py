"""The ``occtrl`` command: ``occtrl list``, ``occtrl run [PROBLEM] [--out DIR] [-o key=value]``,
``occtrl robots``, ``occtrl view [ROBOT]``.

A user's mistake (unknown name, unreadable file, bad option) prints one line on stderr and
exits with status 2; no traceback. Ctrl-C exits with status 130.
"""

from __future__ import annotations

import argparse
import atexit
import os
import signal
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from .exceptions import OcctrlError

if TYPE_CHECKING:
    from .catalog import Problem

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        sys.stderr.write(f"occtrl: error: {message}\n")
        raise SystemExit(EXIT_USAGE)


def _cmd_list(args: argparse.Namespace) -> int:
    from . import catalog

    for p in catalog.discover(args.problems or ()).values():
        mark = " (default)" if p.default else ""
        print(f"{p.name:28s} {p.description}{mark}")
    return 0


def _cmd_robots(args: argparse.Namespace) -> int:
    from . import robots

    for name in robots.names():
        t0 = time.perf_counter()
        r = robots.load(name)
        dt = time.perf_counter() - t0
        frames = ", ".join(f"{k}={v}" for k, v in r.frames.items())
        print(f"{name:16s} nq={r.nq:<3d} nv={r.nv:<3d} load {dt:5.2f} s  {frames}")
    return 0


def _problem_help(prob: Problem) -> str:
    """The options of a problem, one line each: type, range or choices, default, help."""
    lines = [f"\n{prob.name}: {prob.description}", "", "problem options (-o KEY=VALUE):"]
    lines += [f"  {o.describe()}" for o in prob.options.values()] or ["  (none)"]
    return "\n".join(lines) + "\n"


def _cmd_run(args: argparse.Namespace) -> int:
    from . import catalog
    from .options import parse_options

    # figures go to files: Agg, unless the user chose (read when matplotlib is first imported,
    # by the problem's module below)
    os.environ.setdefault("MPLBACKEND", "Agg")
    prob = catalog.get(args.problem, args.problems or ())
    if args.help:
        args.parser.print_help()
        sys.stdout.write(_problem_help(prob))
        return 0
    options = parse_options(args.option or [], prob.options)
    out = Path(args.out) if args.out else Path("results") / prob.name
    sys.stderr.write(f"[occtrl] {prob.name}: {prob.description}\n")
    t0, c0 = time.perf_counter(), time.process_time()
    metrics = prob.run(out, **options)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    sys.stderr.write(f"[occtrl] done in {wall:.1f} s ({cpu:.1f} s CPU); artifacts in {out}/\n")
    for key, value in metrics.items():
        if isinstance(value, (int, float, str, bool)):
            print(f"{key}: {value}")
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    from . import robots, viz

    robot = robots.load(args.robot)
    # SIGTERM exits through the `with` too, so the viewer's Meshcat server is ended
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    with viz.MeshcatViewer(robot, host=args.host) as viewer:
        viewer.display(robot.q0)
        print(f"Meshcat viewer: {viewer.url}  (Ctrl-C to stop)", flush=True)
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for documentation and tests)."""
    parser = _Parser(prog="occtrl", description="Learning control: demonstrations to controllers.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    folders = {"action": "append", "metavar": "DIR", "help": "extra problem folder, searched first (repeatable; also $OCCTRL_PROBLEMS)"}
    p = sub.add_parser("list", help="list the problems, one line each")
    p.add_argument("--problems", **folders)
    p.set_defaults(func=_cmd_list)
    p = sub.add_parser("run", help="solve a problem (the default one when no name is given)", add_help=False,
                       description="Solve a problem into an output folder, written all at once (a failed run leaves none).")
    p.add_argument("problem", nargs="?", help="problem name (see 'occtrl list')")
    p.add_argument("-h", "--help", action="store_true", help="show this help and the problem's options")
    p.add_argument("--out", help="output folder (default ./results/PROBLEM); replaced as a whole by a complete run")
    p.add_argument("-o", "--option", action="append", metavar="KEY=VALUE", help="problem option, repeatable (see --help)")
    p.add_argument("--problems", **folders)
    p.set_defaults(func=_cmd_run, parser=p)
    p = sub.add_parser("robots", help="list the robots that can be loaded (name, nq, nv, frames)")
    p.set_defaults(func=_cmd_robots)
    p = sub.add_parser("view", help="open the live Meshcat viewer with a robot (on loopback unless --host)")
    p.add_argument("robot", nargs="?", default="talos")
    p.add_argument("--host", default="127.0.0.1",
                   help="address the viewer's web page listens on (default 127.0.0.1; 0.0.0.0 makes it reachable from other hosts)")
    p.set_defaults(func=_cmd_view)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``occtrl`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (OcctrlError, OSError) as exc:
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        sys.stderr.write(f"occtrl: error: {msg}\n")
        return EXIT_USAGE
    except KeyboardInterrupt:
        sys.stderr.write("occtrl: interrupted\n")
        return 130


def console() -> None:
    """``occtrl`` and ``python -m occtrl``: :func:`main`, then exit without the interpreter's
    module teardown (0.5 s with scipy and matplotlib loaded, a tenth of the main job): the
    exit handlers run and the streams are flushed first, so nothing is lost."""
    code = main()
    atexit._run_exitfuncs()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":  # pragma: no cover
    console()
