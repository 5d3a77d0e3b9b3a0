"""scripts/mutation.py: its module table agrees with [tool.mutmut], the per-module project it
writes is what mutmut reads, and the score is computed from mutmut's verdicts as documented."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def mutation():
    spec = importlib.util.spec_from_file_location("mutation_script", ROOT / "scripts" / "mutation.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_modules_match_the_mutmut_config(mutation):
    tool = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["mutmut"]
    assert set(mutation.MIRROR_TESTS) == set(tool["only_mutate"])
    assert {t for tests in mutation.MIRROR_TESTS.values() for t in tests} == set(tool["pytest_add_cli_args_test_selection"])
    for module, tests in mutation.MIRROR_TESTS.items():
        assert (ROOT / module).is_file(), module
        assert all((ROOT / t).is_file() for t in tests), tests


def test_module_project_narrows_the_config(mutation, tmp_path, monkeypatch):
    monkeypatch.setattr(mutation, "WORK", tmp_path)
    tool = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]
    folder = mutation._prepare("occtrl/refine/weights.py", tool, fresh=False)
    written = tomllib.loads((folder / "pyproject.toml").read_text(encoding="utf-8"))["tool"]
    assert written["mutmut"]["only_mutate"] == ["occtrl/refine/weights.py"]
    assert written["mutmut"]["pytest_add_cli_args_test_selection"] == ["tests/test_weights.py"]
    assert written["mutmut"]["do_not_mutate_patterns"] == tool["mutmut"]["do_not_mutate_patterns"]
    assert written["pytest"]["ini_options"]["filterwarnings"] == tool["pytest"]["ini_options"]["filterwarnings"]
    assert (folder / "occtrl").resolve() == ROOT / "occtrl" and (folder / "tests").resolve() == ROOT / "tests"


def test_score_from_verdicts(mutation, tmp_path, monkeypatch):
    monkeypatch.setattr(mutation, "WORK", tmp_path)
    module = "occtrl/refine/weights.py"
    meta = tmp_path / "occtrl.refine.weights" / "mutants" / (module + ".meta")
    meta.parent.mkdir(parents=True)
    # 5 killed (1, 3), 2 crashed (-11, -6), 1 timeout (36), 2 survived (0), 1 no test (33), 1 skipped (34), 1 not run
    codes = [1, 1, 1, 3, 1, -11, -6, 36, 0, 0, 33, 34, None]
    meta.write_text(json.dumps({"exit_code_by_key": {f"m{i}": c for i, c in enumerate(codes)}}))
    row = mutation._row(module)
    assert (row["mutants"], row["killed"], row["crashed"], row["timeout"], row["survived"], row["other"], row["not_run"]) == (13, 5, 2, 1, 2, 1, 1)
    assert row["score"] == pytest.approx(100.0 * 8 / 12)
    assert row["survivors"] == ["m10", "m12", "m8", "m9"]
