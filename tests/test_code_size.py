"""Code size limits of the library (issue 12): no module over 600 lines, no function over 80.

Every module under ``occtrl/`` is parsed with :mod:`ast`. A function's size runs from its
``def`` line to its last line (docstring, nested functions and comments included; decorators
not). An exception needs an entry in :data:`ALLOWED` with the reason it is kept whole (say,
a derivation that reads better in one piece); an entry that is no longer needed fails too,
so the list cannot go stale.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LIBRARY = ROOT / "occtrl"
MAX_MODULE_LINES = 600
MAX_FUNCTION_LINES = 80

# "path relative to the repository" (a module) or "path::Class.function" -> why it stays over the limit
ALLOWED: dict[str, str] = {
}


def function_sizes(source: str) -> dict[str, int]:
    """Lines of every function and method in ``source``, by qualified name (``Class.method``,
    ``outer.inner``)."""
    sizes: dict[str, int] = {}

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                name = prefix + child.name
                if not isinstance(child, ast.ClassDef):
                    sizes[name] = child.end_lineno - child.lineno + 1
                visit(child, name + ".")
            else:
                visit(child, prefix)

    visit(ast.parse(source), "")
    return sizes


def oversized() -> dict[str, int]:
    """Every module over :data:`MAX_MODULE_LINES` and function over :data:`MAX_FUNCTION_LINES`
    in the library, with its size in lines."""
    found: dict[str, int] = {}
    for path in sorted(LIBRARY.rglob("*.py")):
        source = path.read_text(encoding="utf-8")
        rel = path.relative_to(ROOT).as_posix()
        n = len(source.splitlines())
        if n > MAX_MODULE_LINES:
            found[rel] = n
        for name, size in function_sizes(source).items():
            if size > MAX_FUNCTION_LINES:
                found[f"{rel}::{name}"] = size
    return found


def test_function_sizes_are_measured_from_def_to_last_line():
    source = (
        "class A:\n"
        "    @staticmethod\n"  # not counted
        "    def f():\n"  # line 1 of f
        '        """doc"""\n'  # 2
        + "".join(f"        x{i} = {i}\n" for i in range(79))  # 3 .. 81
        + "\n"  # 82
        "        def g():\n"  # 83, line 1 of g
        "            return 1\n"  # 84, 2
        "        return g\n"  # 85
        "async def h():\n"
        "    pass\n"
    )
    assert function_sizes(source) == {"A.f": 85, "A.f.g": 2, "h": 2}


def test_the_library_is_scanned():
    modules = list(LIBRARY.rglob("*.py"))
    assert len(modules) > 50 and any(p.name == "ioc_kkt.py" for p in modules)


def test_every_allowed_entry_has_a_reason():
    for key, reason in ALLOWED.items():
        assert isinstance(reason, str) and len(reason.split()) >= 3, f"{key}: give the reason it stays over the limit"


def test_no_module_over_600_lines_and_no_function_over_80():
    found = oversized()
    over = {k: v for k, v in found.items() if k not in ALLOWED}
    assert not over, (
        f"over the limits (modules > {MAX_MODULE_LINES} lines, functions > {MAX_FUNCTION_LINES}): {over}; split them "
        "into well-named pieces, or add an entry to ALLOWED in tests/test_code_size.py saying why it reads better whole"
    )


def test_allowed_entries_are_still_needed():
    found = oversized()
    stale = [key for key in ALLOWED if key not in found]
    assert not stale, f"{stale} within the limits now: remove them from ALLOWED in tests/test_code_size.py"
