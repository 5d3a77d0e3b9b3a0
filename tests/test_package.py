"""The package surface: every subpackage the README shows is an attribute of ``occtrl``;
importing occtrl (figures included) selects no matplotlib backend and imports no problem."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import occtrl as oc

ROOT = Path(__file__).resolve().parent.parent


def test_readme_subpackages_are_attributes():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    shown = set(re.findall(r"\b(?:oc|occtrl)\.([a-z_]+)\b", readme)) - {"md"}
    assert {"refine", "ds", "data", "models", "control", "ik", "robots", "viz"} <= shown
    for name in sorted(shown):
        assert hasattr(oc, name), f"occtrl.{name} is in the README but not reachable as oc.{name}"
    assert oc.refine.CEM is not None and oc.ds.SEDS is not None
    assert set(oc.__all__) <= set(dir(oc))


def test_no_backend_switch_and_no_problem_import():
    code = (
        "import sys, matplotlib; import occtrl as oc; oc.viz.plots; oc.viz.flow; oc.catalog.discover(); "
        "print(matplotlib.rcParams._get_backend_or_none()); "
        "print(sorted(m for m in sys.modules if m == 'problems' or m.startswith(('problems.', '_occtrl_problems'))))"
    )
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT, check=True, timeout=120).stdout
    assert out.split() == ["None", "[]"]
    library = [p for p in (ROOT / "occtrl").rglob("*.py")]
    for p in library:
        text = p.read_text(encoding="utf-8")
        assert "matplotlib.use(" not in text, p
        assert not re.search(r"^\s*(from|import) problems\b", text, flags=re.M), p
