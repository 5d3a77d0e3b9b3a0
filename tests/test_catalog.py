"""The problem catalog: found by path, loaded without sys.path, options from run()."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from occtrl import catalog
from occtrl.exceptions import InputError, UnknownNameError
from occtrl.options import Option

ROOT = Path(__file__).resolve().parent.parent
USER_PROBLEM = '''
from typing import Annotated
from occtrl.options import Range
from ._helper import SCALE

NAME = "{name}"
DESCRIPTION = "a user's problem"


def run(out_dir, k: Annotated[int, Range(1, 3)] = 2, fail: bool = False):
    """Write k.

    Args:
        k: a small number.
        fail: raise in the middle of the run.
    """
    (out_dir / "k.txt").write_text(str(SCALE * k))
    if fail:
        raise RuntimeError("the run failed")
    return {{"k": k}}
'''


def user_folder(tmp_path: Path, name: str = "user_problem") -> Path:
    folder = tmp_path / "my_problems"
    folder.mkdir()
    (folder / "_helper.py").write_text("SCALE = 10\n")
    (folder / "mine.py").write_text(USER_PROBLEM.format(name=name))
    (folder / "notes.py").write_text("x = 1\n")  # no NAME: not a problem
    return folder


def test_listing_parses_and_imports_nothing():
    before = set(sys.modules)
    probs = catalog.discover()
    assert {"hsmm_lqt_talos", "lasa_demos", "ilc_dmp", "viapoint_rl"} <= set(probs)
    assert list(probs) == sorted(probs)
    assert [p.name for p in probs.values() if p.default] == ["hsmm_lqt_talos"]
    assert all(p.file.parent == ROOT / "problems" for p in probs.values())
    assert not any(m.startswith("_occtrl_problems_") or m == "problems" for m in set(sys.modules) - before)


def test_every_option_is_declared_with_a_domain_and_help():
    for name, prob in catalog.discover().items():
        assert prob.module.run.__module__.startswith("_occtrl_problems_")  # loaded by path
        for opt in prob.options.values():
            assert isinstance(opt, Option)
            assert opt.help, f"{name}: option {opt.name} has no help line in run()'s docstring"
            assert opt.type is bool or opt.domain is not None, f"{name}: option {opt.name} has no range or choices"
            assert opt.check(opt.default) == opt.default, f"{name}: default of {opt.name} outside its domain"


def test_user_folder_explicit_and_by_environment(tmp_path, monkeypatch):
    folder = user_folder(tmp_path)
    prob = catalog.get("user_problem", [folder])
    assert prob.file == folder / "mine.py" and "user_problem" not in catalog.discover()
    assert list(prob.options) == ["k", "fail"] and prob.options["k"].help == "a small number."
    m = prob.run(tmp_path / "out", k=3)
    assert m == {"k": 3} and (tmp_path / "out" / "k.txt").read_text() == "30"  # relative import of _helper
    saved = json.loads((tmp_path / "out" / "run.json").read_text())
    assert saved["problem"] == "user_problem" and saved["options"] == {"k": 3, "fail": False}
    assert json.loads((tmp_path / "out" / "metrics.json").read_text()) == {"k": 3}
    with pytest.raises(InputError, match="option k: 4 is outside"):
        prob.run(tmp_path / "never", k=4)
    with pytest.raises(RuntimeError, match="the run failed"):
        prob.run(tmp_path / "failed" / "out", fail=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["my_problems", "out"]  # nothing from the failures
    monkeypatch.setenv(catalog.ENV_VAR, str(folder))
    assert catalog.get("user_problem").file == folder / "mine.py"


def test_earlier_folders_win_and_duplicates_are_reported(tmp_path):
    folder = user_folder(tmp_path, name="lasa_demos")
    assert catalog.get("lasa_demos", [folder]).file == folder / "mine.py"
    assert catalog.get("lasa_demos").file == ROOT / "problems" / "lasa_demos.py"
    (folder / "again.py").write_text(USER_PROBLEM.format(name="lasa_demos"))
    with pytest.raises(InputError, match="'lasa_demos' is defined twice"):
        catalog.discover([folder])
    with pytest.raises(InputError, match="does not exist"):
        catalog.discover([tmp_path / "nowhere"])
    with pytest.raises(UnknownNameError, match="did you mean 'lasa_demos'"):
        catalog.get("lasa_demo")


def test_a_problems_folder_in_the_working_directory_cannot_shadow(tmp_path):
    cwd = tmp_path / "work"
    (cwd / "problems").mkdir(parents=True)
    (cwd / "problems" / "__init__.py").write_text("raise SystemExit('the cwd problems package was imported')\n")
    (cwd / "problems" / "lasa_demos.py").write_text("NAME = 'lasa_demos'\nDESCRIPTION = 'FAKE'\n")
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    env.pop(catalog.ENV_VAR, None)
    run = lambda *a: subprocess.run([sys.executable, "-m", "occtrl", *a], cwd=cwd, env=env, capture_output=True, text=True, timeout=300)  # noqa: E731
    p = run("list")
    assert p.returncode == 0 and "FAKE" not in p.stdout and "LASA handwriting demos" in p.stdout
    p = run("run", "lasa_demos", "-o", "n_demos=2", "--out", str(tmp_path / "out"))
    assert p.returncode == 0, p.stderr
    assert json.loads((tmp_path / "out" / "metrics.json").read_text())["n_demos"] == 2


def test_problems_are_data_of_the_install_not_a_package(tmp_path, monkeypatch):
    from setuptools import find_packages

    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11

    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    packages = find_packages(str(ROOT), include=cfg["packages"]["find"]["include"])
    assert "occtrl" in packages and not any(p.split(".")[0] == "problems" for p in packages)
    assert cfg["data-files"]["share/occtrl/problems"] == ["problems/*.py"]
    # where a wheel puts them: <prefix>/share/occtrl/problems, searched after the source tree
    installed = tmp_path / "share" / "occtrl" / "problems"
    installed.mkdir(parents=True)
    monkeypatch.setattr(sys, "prefix", str(tmp_path))
    assert catalog.builtin_folders() == [ROOT / "problems", installed]
