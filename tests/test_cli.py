import json
import subprocess
import sys

import pytest

from occtrl import cli


def run(*args):
    return subprocess.run([sys.executable, "-m", "occtrl", *args], capture_output=True, text=True, timeout=300)


def test_help_everywhere():
    for args in ([], ["list"], ["run"], ["robots"], ["view"]):
        p = run(*args, "--help")
        assert p.returncode == 0 and "usage" in p.stdout


def test_list_and_robots():
    p = run("list")
    assert p.returncode == 0 and "lasa_demos" in p.stdout
    p = run("robots")
    assert p.returncode == 0
    assert "talos" in p.stdout and "nq=39" in p.stdout and "nv=38" in p.stdout


@pytest.mark.parametrize(
    "args, match",
    [
        (["run", "no_such_problem"], "unknown problem"),
        (["run", "lasa_demos", "-o", "shape=Snak"], "unknown LASA shape 'Snak'"),
        (["run", "lasa_demos", "-o", "n_demos=three"], "not a valid int"),
        (["run", "lasa_demos", "-o", "colour=red"], "unknown option"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_user_mistakes_one_line_exit_2(args, match):
    p = run(*args)
    assert p.returncode == 2
    lines = [l for l in p.stderr.splitlines() if l.startswith("occtrl:")]
    assert len(lines) == 1 and match in lines[0]
    assert "Traceback" not in p.stderr


def test_unwritable_output(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert cli.main(["run", "lasa_demos", "--out", str(blocker / "sub")]) == 2


def test_run_writes_artifacts(tmp_path):
    assert cli.main(["run", "lasa_demos", "--out", str(tmp_path), "-o", "n_demos=3"]) == 0
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["n_demos"] == 3 and m["velocity_fd_rmse_mm_s"] < 1.0
    assert (tmp_path / "demos.png").stat().st_size > 10_000
