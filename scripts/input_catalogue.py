"""Catalogue of bad, degenerate and valid inputs over occtrl's public API (issue 15).

Every case (``scripts/_catalogue_cases.py``: an entry point with one argument replaced by a
variant of it: NaN/inf entries, empty and ragged arrays, wrong shapes, strings, scales
1e-160..1e160, identical points, one sample, zero/negative/fractional/huge sizes, crossed
or infinite bounds, indefinite covariances, ...) runs in a worker process with a timeout;
a worker that overruns is killed (the case is a hang) and a new one started. Each case is
classified as

==============  ==========================================================================
ok              returned, every number in the result finite
clear           raised an occtrl exception, or a ValueError/TypeError naming the argument
obscure         any other exception (numpy/scipy/linalg, ZeroDivision, Index/KeyError, a
                ValueError/TypeError not naming the argument, MemoryError, ...)
nonfinite       returned with a NaN or inf in the result
mutation        changed one of its inputs (arguments compared before and after)
hang            did not return within the case's timeout
crash           the worker process died (or the catalogue could not build the case)
==============  ==========================================================================

NaN and inf with a documented meaning are not non-finite results: a GMM's unknown data
range (``from_params`` without one), the IOC residuals a method does not compute, ``+-inf``
bounds (no bound: constraints, joint velocity limits) and ``best_cost`` before any rollout.

Run (about 6000 cases; under a minute on one core)::

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 PYTHONPATH=. nice -n 10 python scripts/input_catalogue.py

``--api GMM.fit`` keeps the entry points whose name starts with it, ``--sample N`` an evenly
spaced sample of N cases, ``--json PATH`` the report (default
``results/input_catalogue.json``); exit status 1 when a hang, non-finite result, mutation
or crash occurred or the obscure errors exceed ``--max-obscure`` (default 20).
"""

from __future__ import annotations

import argparse
import copy
import json
import multiprocessing as mp
import os
import sys
import time
import types
import warnings
from collections import Counter
from pathlib import Path
from typing import Any

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's occtrl

import numpy as np  # noqa: E402

CATEGORIES = ("ok", "clear", "obscure", "nonfinite", "mutation", "hang", "crash")
#: Exceptions whose message is enough when it names the argument (or what is wrong with it).
_NAMING = (ValueError, TypeError)
#: Memory of a worker (bytes): an absurd size is a MemoryError, not the machine's swap.
_MEMORY = 4 * 2**30


# ---------------------------------------------------------------- inspection of results
def _numbers(obj: Any, depth: int = 0, seen: set[int] | None = None) -> list[np.ndarray]:
    """The numeric arrays and scalars reachable from a result (models: their attributes)."""
    seen = set() if seen is None else seen
    if id(obj) in seen or depth > 4:
        return []
    seen.add(id(obj))
    if isinstance(obj, (bool, np.bool_, str, bytes)) or obj is None:
        return []
    if isinstance(obj, (int, np.integer)):
        return []  # (finite; 10**30 would make an object array)
    if isinstance(obj, (float, complex, np.number)):
        return [np.asarray(obj)]
    if isinstance(obj, np.ndarray):
        return [obj] if obj.dtype.kind in "iufc" else []
    if isinstance(obj, dict):
        return [a for v in obj.values() for a in _numbers(v, depth + 1, seen)]
    if isinstance(obj, (list, tuple)):
        return [a for v in obj[:50] for a in _numbers(v, depth + 1, seen)]
    attrs = getattr(obj, "__dict__", None)
    if attrs is None and hasattr(obj, "__slots__"):
        attrs = {s: getattr(obj, s, None) for s in obj.__slots__}
    if not attrs:
        return []
    skip = _SENTINELS.get(type(obj).__name__, frozenset())
    inf_ok = _INFINITE_OK.get(type(obj).__name__, frozenset())
    public = {k: v for k, v in attrs.items() if (not k.startswith("_") or k.endswith("_")) and k not in skip}
    out = []
    for k, v in public.items():
        arrays = _numbers(v, depth + 1, seen)
        out += [np.where(np.isinf(a), 0.0, a) if k in inf_ok else a for a in arrays]  # (NaN stays)
    return out


def _all_finite(result: Any) -> bool:
    return all(np.isfinite(a).all() for a in _numbers(result))


#: Attributes whose NaN is a documented "unknown" or "not computed" (``GMM.from_params``
#: without a data range, IOC residuals of the methods that have none).
_SENTINELS = {
    "GMM": frozenset({"data_min_", "data_max_"}),
    "IOCResult": frozenset({"residual", "kkt_residual"}),
}
#: Attributes where +-inf means "no bound" / "none yet" (NaN is still a non-finite result).
_INFINITE_OK = {
    "LinearConstraint": frozenset({"upper", "lower"}),
    "OptimizationResult": frozenset({"best_cost"}),  # before any rollout (n_updates=0)
    "JointVelocityLimit": frozenset({"velocity_limit"}),  # inf: an unbounded joint
}


def _same(a: Any, b: Any, depth: int = 0) -> bool:
    """Deep equality of an argument before and after a call (NaN equal to NaN)."""
    if depth > 6:
        return True
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        if not (isinstance(a, np.ndarray) and isinstance(b, np.ndarray)) or a.shape != b.shape or a.dtype != b.dtype:
            return False
        return bool(np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"))
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(_same(x, y, depth + 1) for x, y in zip(a, b))
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k], depth + 1) for k in a)
    if isinstance(a, float) and isinstance(b, float) and np.isnan(a) and np.isnan(b):
        return True
    if hasattr(a, "__dict__") and not isinstance(a, (type, types.FunctionType, types.ModuleType)):
        if type(a) is not type(b):
            return False
        # objects: their fitted state (``name_``) when they have one (models fill caches when
        # used), else their public attributes
        va, vb = vars(a), vars(b)
        keys = [k for k in va if k.endswith("_") and not k.startswith("_")] or [k for k in va if not k.startswith("_")]
        return all(k in vb and _same(va[k], vb[k], depth + 1) for k in keys)
    try:
        return bool(a == b)
    except Exception:
        return True


def _names_input(message: str, slot: str) -> bool:
    """Whether an error message names the argument as a word (or its last word:
    ``n_components`` -> ``components``); names of one or two letters (``C``, ``dt``) must
    match with their case."""
    import re

    keys = {slot, slot.split("_")[-1]}
    for k in keys:
        flags = 0 if len(k) <= 2 else re.IGNORECASE
        if k and re.search(rf"(?<![A-Za-z0-9_]){re.escape(k)}(?![A-Za-z0-9_])", message, flags):
            return True
    return False


def classify(case: tuple[str, str, str]) -> dict[str, Any]:
    """Run one case in this process and classify it."""
    from _catalogue_cases import build

    import occtrl as oc

    try:
        api, args = build(case)
    except Exception as exc:  # a bug of the catalogue, not of occtrl: reported, never hidden
        return {"case": list(case), "category": "crash", "error": f"catalogue: case not built ({type(exc).__name__}: {exc})"}
    before = copy.deepcopy(args)
    out: dict[str, Any] = {"case": list(case)}
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = api.call(**args)
    except Exception as exc:  # the point: every exception is classified
        msg = str(exc)
        if isinstance(exc, oc.OcctrlError):
            cat = "clear"
        elif isinstance(exc, _NAMING) and not _raw_numpy(exc) and _names_input(msg, case[1]):
            cat = "clear"
        else:
            cat = "obscure"
        out.update(category=cat, error=f"{type(exc).__name__}: {msg}"[:300], where=_origin(exc))
    else:
        try:
            out["category"] = "ok" if _all_finite(result) else "nonfinite"
        except Exception as exc:  # a result the inspection cannot read: reported, never hidden
            out.update(category="crash", error=f"catalogue: result not inspected ({type(exc).__name__}: {exc})"[:300])
    mutated = [k for k in args if not _same(before[k], args[k])]
    if mutated:
        out.update(category="mutation", mutated=mutated)
    out["seconds"] = round(time.perf_counter() - t0, 3)
    return out


def _raw_numpy(exc: BaseException) -> bool:
    """An exception raised inside numpy/scipy (not by occtrl's own checks)."""
    return _origin(exc).split(":")[0].split("/")[0] in ("numpy", "scipy")


def _origin(exc: BaseException) -> str:
    """``package/module.py:line`` of the innermost frame that raised."""
    tb = exc.__traceback__
    while tb is not None and tb.tb_next is not None:
        tb = tb.tb_next
    if tb is None:
        return ""
    path = Path(tb.tb_frame.f_code.co_filename)
    parts = path.parts
    for root in ("occtrl", "numpy", "scipy", "casadi", "sklearn"):
        if root in parts:
            i = len(parts) - 1 - parts[::-1].index(root)
            return "/".join(parts[i:]) + f":{tb.tb_lineno}"
    return f"{path.name}:{tb.tb_lineno}"


# ---------------------------------------------------------------- workers
def _worker(conn: Any) -> None:
    try:
        import resource

        resource.setrlimit(resource.RLIMIT_AS, (_MEMORY, _MEMORY))
    except (ImportError, ValueError, OSError):
        pass
    import _catalogue_cases  # noqa: F401  (imports occtrl once per worker)

    while True:
        case = conn.recv()
        if case is None:
            return
        conn.send(classify(tuple(case)))


class Worker:
    """A worker process fed one case at a time; replaced after a hang or a crash."""

    def __init__(self) -> None:
        ctx = mp.get_context("spawn")
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker, args=(child,), daemon=True)
        self.proc.start()
        self.started = False  # until its first case (the import of occtrl) has run

    def run(self, case: tuple[str, str, str], timeout: float) -> dict[str, Any]:
        self.conn.send(case)
        t0 = time.perf_counter()
        limit = timeout if self.started else timeout + 30.0  # (the first case imports occtrl)
        while time.perf_counter() - t0 < limit:
            if self.conn.poll(0.05):
                try:
                    return self.conn.recv()
                except (EOFError, OSError):  # the worker died
                    break
            if not self.proc.is_alive():
                break
        else:
            return self._lost(case, "hang", timeout)
        self.proc.join(10)  # a dying worker closes its pipe before it exits
        return self._lost(case, "crash", timeout)

    def _lost(self, case: tuple[str, str, str], cat: str, timeout: float) -> dict[str, Any]:
        code = self.proc.exitcode
        self.proc.kill()
        self.proc.join()
        out = {"case": list(case), "category": cat, "seconds": timeout}
        if cat == "crash":
            out["error"] = f"worker exit code {code}"
        return out

    def close(self) -> None:
        if self.proc.is_alive():
            self.conn.send(None)
            self.proc.join(5)
            if self.proc.is_alive():
                self.proc.kill()


def _fresh_worker() -> Worker:
    worker = Worker()
    warm = worker.run(("time_weights", "valid", "valid"), 60.0)  # imports occtrl before the clock runs
    if warm["category"] in ("hang", "crash"):
        raise RuntimeError(f"the worker process does not start: {warm}")
    worker.started = True
    return worker


def run_cases(cases: list[tuple[str, str, str]], progress: bool = False) -> list[dict[str, Any]]:
    """Classify ``cases`` in one worker process, restarted after a hang or a crash; the
    files the loader cases write go to a temporary folder removed at the end."""
    import tempfile

    from _catalogue_cases import API_BY_NAME

    results = []
    with tempfile.TemporaryDirectory(prefix="occtrl-catalogue-") as tmp:
        os.environ["OCCTRL_CATALOGUE_TMP"] = tmp  # (inherited by the workers)
        worker = _fresh_worker()
        for i, case in enumerate(cases):
            res = worker.run(case, API_BY_NAME[case[0]].timeout)
            if res["category"] in ("hang", "crash"):
                worker = _fresh_worker()
            results.append(res)
            if progress and (i + 1) % 50 == 0:
                print(f"  {i + 1}/{len(cases)}", file=sys.stderr, flush=True)
        worker.close()
    return results


# ---------------------------------------------------------------- report
def table(results: list[dict[str, Any]]) -> str:
    """A summary table: one row per entry point, one column per category, and the totals."""
    per: dict[str, Counter[str]] = {}
    for r in results:
        per.setdefault(r["case"][0], Counter())[r["category"]] += 1
    width = max([len(k) for k in per] + [5])
    head = f"{'api':<{width}} " + " ".join(f"{c:>9}" for c in CATEGORIES) + f" {'total':>6}"
    lines = [head, "-" * len(head)]
    total: Counter[str] = Counter()
    for name, cnt in per.items():
        total.update(cnt)
        lines.append(f"{name:<{width}} " + " ".join(f"{cnt[c]:>9}" for c in CATEGORIES) + f" {sum(cnt.values()):>6}")
    lines += ["-" * len(head), f"{'TOTAL':<{width}} " + " ".join(f"{total[c]:>9}" for c in CATEGORIES) + f" {len(results):>6}"]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from _catalogue_cases import cases as all_cases

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--api", default="", help="only entry points whose name starts with this")
    p.add_argument("--sample", type=int, default=0, help="an evenly spaced sample of this many cases")
    p.add_argument("--json", default="results/input_catalogue.json", help="where to write the report")
    p.add_argument("--max-obscure", type=int, default=20)
    p.add_argument("--show", default="obscure,nonfinite,mutation,hang,crash", help="categories whose cases are listed")
    a = p.parse_args(argv)
    cases = [c for c in all_cases() if c[0].startswith(a.api)]
    if a.sample and a.sample < len(cases):
        cases = [cases[i] for i in np.linspace(0, len(cases) - 1, a.sample).round().astype(int)]
    t0 = time.perf_counter()
    results = run_cases(cases, progress=True)
    wall = time.perf_counter() - t0
    show = set(a.show.split(","))
    for r in results:
        if r["category"] in show:
            print(f"{r['category']:>9}  {'/'.join(r['case'])}: {r.get('error', r.get('mutated', ''))} [{r.get('where', '')}]")
    print(table(results))
    print(f"{len(results)} cases in {wall:.0f} s")
    count = Counter(r["category"] for r in results)
    out = Path(a.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    per_api: dict[str, Counter[str]] = {}
    for r in results:
        per_api.setdefault(r["case"][0], Counter())[r["category"]] += 1
    report = {"counts": dict(count), "per_api": {k: dict(v) for k, v in per_api.items()}, "seconds": round(wall, 1), "results": results}
    out.write_text(json.dumps(report, indent=1))
    bad = sum(count[c] for c in ("nonfinite", "mutation", "hang", "crash"))
    return int(bad > 0 or count["obscure"] > a.max_obscure)


if __name__ == "__main__":
    sys.exit(main())
