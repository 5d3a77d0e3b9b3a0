"""Mutation testing of the numerical core, one module at a time (long: not part of CI).

For each module the script prepares ``build/mutation/<module>/``: a ``pyproject.toml`` with
the repository's ``[tool.pytest.ini_options]`` and ``[tool.mutmut]``, except that
``only_mutate`` is that one module and the test selection is only its mirror tests, and
links to ``occtrl/`` and ``tests/``. It runs ``mutmut run`` there (mutmut copies the code
into ``mutants/``, so the checkout is never changed), reads the verdicts mutmut stores beside
each mutated file (``mutants/<path>.meta``) and prints one table row per module and the
surviving mutants (``--diff`` shows each one's diff). Without ``--fresh`` a second run lets
mutmut reuse its cache (it reruns the mutants whose function or tests it finds changed; a
changed test file reruns all of its module); ``--fresh`` starts over, as the README's figures do.

Usage::

    nice -n 10 python scripts/mutation.py                        # every module of the table
    nice -n 10 python scripts/mutation.py weights nullspace      # modules by stem or path
    python scripts/mutation.py --report weights                  # table of the last run only
    python scripts/mutation.py --list

Score = (killed + crashed + timeout) / (mutants - skipped): mutmut's score, with mutants that crash
the test process (a mutated call into a C kernel) counted as killed; "no test" mutants (no test
reaches their function) and "not run" ones (a stopped run) count as not killed. ``--max-children``
(default 1) is mutmut's number of worker processes.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
WORK = ROOT / "build" / "mutation"

# module -> its mirror tests (tests/test_<module>.py, plus the tests of the module it was split from)
MIRROR_TESTS: dict[str, list[str]] = {
    "occtrl/refine/weights.py": ["tests/test_weights.py"],
    "occtrl/ik/solvers/nullspace.py": ["tests/test_nullspace.py"],
    "occtrl/models/segment_recursions.py": ["tests/test_segments.py"],
    "occtrl/models/segments.py": ["tests/test_segments.py"],
    "occtrl/control/lqt_solution.py": ["tests/test_lqt.py"],
    "occtrl/control/lqt.py": ["tests/test_lqt.py"],
    "occtrl/models/gaussian.py": ["tests/test_gaussian.py"],
    "occtrl/qp/equality_box_qp.py": ["tests/test_equality_box_qp.py"],
    "occtrl/models/hsmm.py": ["tests/test_hsmm.py"],
    "occtrl/models/markov_model.py": ["tests/test_hmm.py", "tests/test_hsmm.py"],
    "occtrl/models/promp.py": ["tests/test_promp.py"],
    "occtrl/models/gmm.py": ["tests/test_gmm.py"],
    "occtrl/control/_riccati.py": ["tests/test_riccati.py"],
    "occtrl/qp/hierarchy.py": ["tests/test_hierarchy.py"],
}

# mutmut's exit-code verdicts (mutmut.stats.status_by_exit_code), grouped as the table shows them.
# A mutant whose tests crash the process (SIGSEGV -11, SIGABRT -6, SIGKILL -9: a mutated call
# into the C kernels) failed the suite: counted as killed here (mutmut reports it as
# "segfault" / "suspicious" and leaves it out of its own score).
_KILLED, _SURVIVED, _TIMEOUT, _SKIPPED = {1, 3}, {0}, {24, -24, 36, 152, 255}, {34}
_CRASHED = {-11, -6, -9}


def _toml_value(value: object) -> str:
    # strings, numbers, booleans and lists of them: JSON spells them as TOML does
    return json.dumps(value)


def _project_config() -> dict:
    with open(ROOT / "pyproject.toml", "rb") as f:
        data = tomllib.load(f)
    return data.get("tool", {})


def _module_dir(module: str) -> Path:
    return WORK / module.removesuffix(".py").replace("/", ".")


def _prepare(module: str, tool: dict, fresh: bool) -> Path:
    """The module's project folder: links to the sources and tests, its own pyproject.toml."""
    folder = _module_dir(module)
    if fresh and folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for name in ("occtrl", "tests"):
        link = folder / name
        if not link.is_symlink():
            link.symlink_to(ROOT / name, target_is_directory=True)
    mutmut = dict(tool.get("mutmut", {}))
    mutmut["only_mutate"] = [module]
    mutmut["pytest_add_cli_args_test_selection"] = MIRROR_TESTS[module]
    lines = ["[tool.pytest.ini_options]"]
    lines += [f"{k} = {_toml_value(v)}" for k, v in tool.get("pytest", {}).get("ini_options", {}).items() if k != "testpaths"]
    lines += ["", "[tool.mutmut]"]
    lines += [f"{k} = {_toml_value(v)}" for k, v in mutmut.items()]
    (folder / "pyproject.toml").write_text("\n".join(lines) + "\n")
    return folder


def _verdicts(module: str) -> dict[str, int | None]:
    meta = _module_dir(module) / "mutants" / (module + ".meta")
    if not meta.exists():
        return {}
    return json.loads(meta.read_text())["exit_code_by_key"]


def _row(module: str) -> dict[str, object]:
    codes = _verdicts(module)
    count = lambda group: sum(c in group for c in codes.values())  # noqa: E731
    killed, crashed, survived = count(_KILLED), count(_CRASHED), count(_SURVIVED)
    timeout, skipped = count(_TIMEOUT), count(_SKIPPED)
    not_run = sum(c is None for c in codes.values())  # a run that was stopped
    other = len(codes) - killed - crashed - survived - timeout - skipped - not_run  # no test reaches the function (5, 33)
    tested = len(codes) - skipped
    score = 100.0 * (killed + crashed + timeout) / tested if tested else float("nan")
    survivors = sorted(k for k, c in codes.items() if c not in _KILLED | _CRASHED | _TIMEOUT | _SKIPPED)
    return dict(module=module, mutants=len(codes), killed=killed, crashed=crashed, survived=survived, timeout=timeout, other=other,
                not_run=not_run, score=score, survivors=survivors)


def _print_table(rows: list[dict[str, object]]) -> None:
    print(f"\n{'module':40s} {'mutants':>7s} {'killed':>6s} {'crashed':>7s} {'timeout':>7s} {'survived':>8s} {'no test':>7s} {'not run':>7s} {'score %':>7s}")
    for r in rows:
        print(f"{r['module']:40s} {r['mutants']:7d} {r['killed']:6d} {r['crashed']:7d} {r['timeout']:7d} {r['survived']:8d} {r['other']:7d} "
              f"{r['not_run']:7d} {r['score']:7.1f}")


def _print_markdown(rows: list[dict[str, object]]) -> None:
    print("\n| module | mirror tests | mutants | killed | crashed | timeout | survived | no test | score |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        tests = ", ".join(Path(t).name for t in MIRROR_TESTS[str(r["module"])])
        if not r["mutants"] or r["not_run"]:
            done = "not run" if not r["mutants"] else f"stopped after {r['mutants'] - r['not_run']} of {r['mutants']}"
            print(f"| `{r['module']}` | {tests} | {done} | | | | | | |")
            continue
        print(f"| `{r['module']}` | {tests} | {r['mutants']} | {r['killed']} | {r['crashed']} | {r['timeout']} | {r['survived']} | {r['other']} "
              f"| {r['score']:.1f} % |")


def _print_survivors(rows: list[dict[str, object]], diff: bool) -> None:
    for r in rows:
        if not r["survivors"]:
            continue
        codes = _verdicts(str(r["module"]))
        print(f"\nsurvivors of {r['module']} (mutmut's verdict code in brackets: 0 survived, 33/5 no test, None not run):")
        for name in r["survivors"]:
            print(f"  {name} [{codes[name]}]")
            if diff:
                out = subprocess.run([sys.executable, "-m", "mutmut", "show", name], cwd=_module_dir(str(r["module"])), capture_output=True, text=True)
                print("    " + out.stdout.strip().replace("\n", "\n    "))


def _select(names: list[str]) -> list[str]:
    if not names:
        return list(MIRROR_TESTS)
    chosen = []
    for name in names:
        hits = [m for m in MIRROR_TESTS if name in (m, Path(m).stem, m.removesuffix(".py").replace("/", "."))]
        if not hits:
            raise SystemExit(f"unknown module {name!r}; --list shows the modules")
        chosen += [h for h in hits if h not in chosen]
    return chosen


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("modules", nargs="*", help="stems (weights) or paths (occtrl/refine/weights.py); default: all")
    parser.add_argument("--list", action="store_true", help="list the modules and their mirror tests")
    parser.add_argument("--report", action="store_true", help="only print the table of the last run")
    parser.add_argument("--fresh", action="store_true", help="discard mutmut's cache of these modules first")
    parser.add_argument("--diff", action="store_true", help="show the diff of every survivor")
    parser.add_argument("--markdown", action="store_true", help="print the table as Markdown (no survivors)")
    parser.add_argument("--max-children", type=int, default=1, help="mutmut worker processes (default 1)")
    args = parser.parse_args()
    if args.list:
        for m, tests in MIRROR_TESTS.items():
            print(f"{m:40s} {' '.join(tests)}")
        return
    modules = _select(args.modules)
    tool = _project_config()
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    env.pop("PYTHONPATH", None)  # mutmut puts its mutants/ copy first on sys.path
    failed = []
    for module in modules:
        if args.report:
            continue
        folder = _prepare(module, tool, args.fresh)
        log = folder / "mutmut.log"
        print(f"=== {module}: mutmut run with {' '.join(MIRROR_TESTS[module])} (output in {log.relative_to(ROOT)})", flush=True)
        start = time.monotonic()
        with open(log, "w") as out:
            cmd = [sys.executable, "-m", "mutmut", "run", "--max-children", str(args.max_children)]
            rc = subprocess.run(cmd, cwd=folder, env=env, stdout=out, stderr=subprocess.STDOUT).returncode
        print(f"    mutmut exit code {rc}, {time.monotonic() - start:.0f} s", flush=True)
        if rc != 0:
            failed.append(module)
            print(log.read_text()[-3000:])
    rows = [_row(m) for m in modules]
    if args.markdown:
        _print_markdown(rows)
    else:
        _print_table(rows)
        _print_survivors(rows, args.diff)
    if failed:
        raise SystemExit(f"mutmut failed on: {', '.join(failed)}")


if __name__ == "__main__":
    main()
