"""The problem catalog: solve scripts found by path, loaded without ``sys.path``.

A problem is a Python file that defines ``NAME`` (str), ``DESCRIPTION`` (one line),
optionally ``DEFAULT = True`` (the problem ``occtrl run`` solves when no name is given), and
``run(out_dir, **options) -> dict`` which writes its artifacts (figures, data) into
``out_dir`` and returns its metrics. Its options are the keyword parameters of ``run()``
(type, domain, default, help: see :mod:`occtrl.options`). ``NAME``, ``DESCRIPTION`` and
``DEFAULT`` are literals, read by parsing the file: listing problems imports none.

Problem folders are searched in this order, the first file that defines a name wins:

1. folders passed explicitly (``occtrl list --problems DIR``, ``discover(path=[...])``);
2. the folders in the environment variable ``OCCTRL_PROBLEMS`` (separated by ``os.pathsep``);
3. the ``problems/`` folder of the source tree the ``occtrl`` package lives in (a checkout
   or an editable install);
4. ``<sys.prefix>/share/occtrl/problems`` (where a wheel installs them).

The files of a folder are imported by path as the submodules of a private package made for
that folder (``_occtrl_problems_<hash>``), never through ``sys.path``, so a ``problems``
folder or package elsewhere (the working directory under ``python -m occtrl``) cannot shadow
them. A folder's ``__init__.py`` is not run; its files may import one another relatively
(``from ._figures import ...``). The library itself never imports a problem.
"""

from __future__ import annotations

import ast
import hashlib
import importlib
import json
import os
import platform
import sys
import time
import types
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .exceptions import InputError, UnknownNameError
from .options import Option, check_options, options_of
from .run_folder import run_folder

#: Environment variable holding extra problem folders.
ENV_VAR = "OCCTRL_PROBLEMS"


@dataclass(frozen=True)
class Problem:
    """A discovered solve script (imported on first use, not to be listed)."""

    name: str
    description: str
    file: Path
    default: bool = False

    @property
    def module(self) -> types.ModuleType:
        """The problem's module, imported by path."""
        return _import(self.file)

    @property
    def options(self) -> dict[str, Option]:
        """Options from the signature of ``run()`` (imports the module)."""
        return options_of(self.module.run)

    def run(self, out_dir: str | Path, **options: Any) -> dict[str, Any]:
        """Check the options, solve into a temporary sibling of ``out_dir`` and move it into
        place when complete (see :func:`occtrl.run_folder.run_folder`), with
        ``metrics.json`` (the returned metrics) and ``run.json`` (problem, options, times,
        machine) beside the artifacts.

        Raises:
            InputError: an unknown option or a value outside its domain (before anything
                is written).
        """
        declared = self.options
        values = check_options(options, declared)
        full = {k: values.get(k, o.default) for k, o in declared.items()}
        manifest = {"problem": self.name, "file": str(self.file), "options": full, **_machine()}
        cpu0, t0 = time.process_time(), time.perf_counter()
        with run_folder(out_dir, manifest) as tmp:
            metrics = self.module.run(tmp, **values)
            (tmp / "metrics.json").write_text(json.dumps(_jsonable(metrics), indent=2, sort_keys=True) + "\n")
            manifest.update(wall_s=time.perf_counter() - t0, cpu_s=time.process_time() - cpu0)
        return metrics


def _machine() -> dict[str, Any]:
    from . import __version__

    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    return {"occtrl_version": __version__, "python": platform.python_version(), "machine": platform.machine(),
            "cpu_count": os.cpu_count(), "cpus_usable": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
            "load_average_at_start": load}


def _jsonable(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.generic):
        return _jsonable(value.item())
    if isinstance(value, float) and not np.isfinite(value):
        return str(value)
    if isinstance(value, Path):
        return str(value)
    return value


# ---------------------------------------------------------------------- folders and import
def builtin_folders() -> list[Path]:
    """The problem folders that ship with occtrl (source tree, then installed data)."""
    root = Path(__file__).resolve().parent.parent
    out = []
    if (root / "pyproject.toml").is_file() and (root / "problems").is_dir():
        out.append(root / "problems")
    out.append(Path(sys.prefix) / "share" / "occtrl" / "problems")
    return [p for p in out if p.is_dir()]


def search_path(path: Iterable[str | Path] = ()) -> list[Path]:
    """The problem folders, in search order (explicit, ``OCCTRL_PROBLEMS``, built-in)."""
    env = [p for p in os.environ.get(ENV_VAR, "").split(os.pathsep) if p]
    seen: dict[Path, None] = {}
    for p in [*path, *env]:
        folder = Path(p).expanduser().resolve()
        if not folder.is_dir():
            raise InputError(f"problem folder {p} does not exist")
        seen.setdefault(folder)
    for folder in builtin_folders():
        seen.setdefault(folder.resolve())
    return list(seen)


def _package_for(folder: Path) -> str:
    """A private package whose ``__path__`` is ``folder`` (made once per folder)."""
    name = "_occtrl_problems_" + hashlib.sha1(str(folder).encode()).hexdigest()[:12]
    if name not in sys.modules:
        pkg = types.ModuleType(name, f"occtrl problems in {folder}")
        pkg.__path__ = [str(folder)]
        pkg.__package__ = name
        sys.modules[name] = pkg
    return name


def _import(file: Path) -> types.ModuleType:
    return importlib.import_module(f"{_package_for(file.parent)}.{file.stem}")


def _declarations(file: Path) -> dict[str, Any]:
    """Top-level ``NAME``/``DESCRIPTION``/``DEFAULT = <literal>`` of a file, by parsing it."""
    try:
        tree = ast.parse(file.read_text(encoding="utf-8"), str(file))
    except (SyntaxError, UnicodeDecodeError) as exc:
        raise InputError(f"problem file {file}: cannot be parsed ({exc})") from None
    out: dict[str, Any] = {}
    for node in tree.body:
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
            key = node.targets[0].id
            if key in ("NAME", "DESCRIPTION", "DEFAULT"):
                try:
                    out[key] = ast.literal_eval(node.value)
                except ValueError:
                    raise InputError(f"problem file {file}: {key} must be a literal") from None
    return out


def discover(path: Iterable[str | Path] = ()) -> dict[str, Problem]:
    """All problems by name, sorted; ``path``: extra folders searched first."""
    return dict(sorted(_discover(path).items()))


def _discover(path: Iterable[str | Path]) -> dict[str, Problem]:
    """All problems by name, in search order."""
    found: dict[str, Problem] = {}
    for folder in search_path(path):
        here: dict[str, Path] = {}
        for file in sorted(folder.glob("*.py")):
            if file.name.startswith("_"):
                continue
            decl = _declarations(file)
            name = decl.get("NAME")
            if not isinstance(name, str):
                continue
            if name in here:
                raise InputError(f"problem {name!r} is defined twice in {folder}: {here[name].name} and {file.name}")
            here[name] = file
            found.setdefault(name, Problem(name, str(decl.get("DESCRIPTION", "")), file, bool(decl.get("DEFAULT", False))))
    return found


def get(name: str | None = None, path: Iterable[str | Path] = ()) -> Problem:
    """The problem called ``name``, or the default one (``DEFAULT = True``; the first in
    search order when several folders declare one)."""
    probs = _discover(path)
    if name is None:
        defaults = [p for p in probs.values() if p.default]
        if not defaults:
            raise UnknownNameError("problem", "(default)", probs)
        return defaults[0]
    if name not in probs:
        raise UnknownNameError("problem", name, probs)
    return probs[name]


__all__ = ["ENV_VAR", "Problem", "builtin_folders", "discover", "get", "search_path"]
