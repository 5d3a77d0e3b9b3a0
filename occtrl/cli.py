"""The ``occtrl`` command: ``occtrl list``, ``occtrl run [PROBLEM] [--out DIR]``, ``occtrl robots``.

A user's mistake (unknown name, unreadable file, bad option) prints one line on stderr and
exits with status 2; no traceback.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .exceptions import OcctrlError

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        sys.stderr.write(f"occtrl: error: {message}\n")
        raise SystemExit(EXIT_USAGE)


def _parse_options(pairs: Sequence[str], types: dict[str, type]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for pair in pairs:
        if "=" not in pair:
            raise OcctrlError(f"option {pair!r} is not of the form key=value")
        key, raw = pair.split("=", 1)
        key = key.strip().replace("-", "_")
        if types and key not in types:
            raise OcctrlError(f"unknown option {key!r}; known: {', '.join(sorted(types)) or 'none'}")
        typ = types.get(key, str)
        try:
            if typ is bool:
                if raw.lower() not in ("1", "0", "true", "false", "yes", "no"):
                    raise ValueError(raw)
                out[key] = raw.lower() in ("1", "true", "yes")
            else:
                out[key] = typ(raw)
        except ValueError:
            raise OcctrlError(f"option {key}: {raw!r} is not a valid {typ.__name__}") from None
    return out


def _cmd_list(args: argparse.Namespace) -> int:
    from . import problems

    for p in problems.discover().values():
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


def _cmd_run(args: argparse.Namespace) -> int:
    from . import problems

    prob = problems.get(args.problem)
    options = _parse_options(args.option or [], prob.options)
    out = Path(args.out) if args.out else Path("results") / prob.name
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".occtrl-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise OcctrlError(f"cannot write to output folder {out}: {exc.strerror or exc}") from None
    sys.stderr.write(f"[occtrl] {prob.name}: {prob.description}\n")
    t0 = time.perf_counter()
    metrics = prob.run(out, **options)
    sys.stderr.write(f"[occtrl] done in {time.perf_counter() - t0:.1f} s; artifacts in {out}/\n")
    for key, value in metrics.items():
        if isinstance(value, (int, float, str, bool)):
            print(f"{key}: {value}")
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    from . import robots, viz

    robot = robots.load(args.robot)
    # SIGTERM exits through the `with` too, so the viewer's Meshcat server is ended
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    with viz.MeshcatViewer(robot) as viewer:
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
    p = sub.add_parser("list", help="list the problems, one line each")
    p.set_defaults(func=_cmd_list)
    p = sub.add_parser("run", help="solve a problem (the default one when no name is given)")
    p.add_argument("problem", nargs="?", help="problem name (see 'occtrl list')")
    p.add_argument("--out", help="output folder (default ./results/PROBLEM)")
    p.add_argument("-o", "--option", action="append", metavar="KEY=VALUE", help="problem option, repeatable")
    p.set_defaults(func=_cmd_run)
    p = sub.add_parser("robots", help="list the robots that can be loaded (name, nq, nv, frames)")
    p.set_defaults(func=_cmd_robots)
    p = sub.add_parser("view", help="open the live Meshcat viewer on localhost with a robot")
    p.add_argument("robot", nargs="?", default="talos")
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


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
