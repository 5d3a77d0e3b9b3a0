"""Discovery of the solve scripts in the top-level ``problems`` package.

A problem is a module of ``problems/`` that defines ``NAME`` (str), ``DESCRIPTION``
(one line) and ``run(out_dir, **options) -> dict`` which writes its artifacts (PNG figures,
``.npz`` data, ``metrics.json``) into ``out_dir`` and returns its metrics. ``DEFAULT = True``
marks the problem ``occtrl run`` solves when no name is given; ``OPTIONS`` may map option
names to their types (``int``, ``float``, ``str``, ``bool``) for the command line. These
declarations are literals, read by parsing the module, so listing problems imports none.
"""

from __future__ import annotations

import ast
import importlib
import json
import os
import pkgutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from .exceptions import UnknownNameError


@dataclass(frozen=True)
class Problem:
    """A discovered solve script (its module is imported on first use, not to list it)."""

    name: str
    description: str
    module_name: str
    default: bool = False
    declared_options: tuple[tuple[str, str], ...] = ()

    @property
    def module(self) -> ModuleType:
        return importlib.import_module(self.module_name)

    def run(self, out_dir: str | Path, **options: Any) -> dict[str, Any]:
        """Create ``out_dir`` and solve; ``metrics.json`` is written atomically at the end."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        metrics = self.module.run(out, **options)
        write_metrics(out / "metrics.json", metrics)
        return metrics

    @property
    def options(self) -> dict[str, type]:
        """Option names and types (read from the module's ``OPTIONS`` without importing it)."""
        return {k: _TYPES[v] for k, v in self.declared_options}


_TYPES = {"int": int, "float": float, "str": str, "bool": bool}


def _literal_assignments(path: Path) -> dict[str, Any]:
    """Top-level ``NAME = <literal>`` assignments of a module, read by parsing it."""
    tree = ast.parse(path.read_text(), str(path))
    out: dict[str, Any] = {}
    for node in tree.body:
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
            key = node.targets[0].id
            if key in ("NAME", "DESCRIPTION", "DEFAULT"):
                out[key] = ast.literal_eval(node.value)
            elif key == "OPTIONS" and isinstance(node.value, ast.Dict):
                out[key] = tuple((ast.literal_eval(k), v.id) for k, v in zip(node.value.keys, node.value.values) if isinstance(v, ast.Name))
    return out


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return str(value)
    return value


def write_metrics(path: Path, metrics: dict[str, Any]) -> None:
    """Write ``metrics`` as JSON through a temporary file and a rename (an interrupted run
    leaves no half-written file)."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".metrics-", suffix=".json")
    try:
        with os.fdopen(fd, "w") as fh:
            json.dump(_jsonable(metrics), fh, indent=2, sort_keys=True)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def discover() -> dict[str, Problem]:
    """All problems, by name, sorted."""
    import problems as pkg  # the top-level package shipped beside occtrl

    found: dict[str, Problem] = {}
    for info in pkgutil.iter_modules(pkg.__path__):
        if info.name.startswith("_"):
            continue
        path = Path(info.module_finder.path) / f"{info.name}.py"  # type: ignore[union-attr]
        decl = _literal_assignments(path)
        if "NAME" not in decl:
            continue
        found[decl["NAME"]] = Problem(
            decl["NAME"], decl.get("DESCRIPTION", ""), f"problems.{info.name}", bool(decl.get("DEFAULT", False)), decl.get("OPTIONS", ())
        )
    return dict(sorted(found.items()))


def get(name: str | None = None) -> Problem:
    """The problem called ``name``, or the default one."""
    probs = discover()
    if name is None:
        defaults = [p for p in probs.values() if p.default]
        if not defaults:
            raise UnknownNameError("problem", "(default)", probs)
        return defaults[0]
    if name not in probs:
        raise UnknownNameError("problem", name, probs)
    return probs[name]
