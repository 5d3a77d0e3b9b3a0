import json
import os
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


@pytest.mark.parametrize(
    "problem, option, match",
    [
        ("lasa_demos", "n_demos=100", "option n_demos: 100 is outside [1, 7]"),
        ("lasa_demos", "n_demos=-1", "option n_demos: -1 is outside [1, 7]"),
        ("hsmm_lqt_talos", "approach_steps=-5", "option approach_steps: -5 is outside [1, 1000]"),
        ("gpr_gmr", "gap_start=nan", "option gap_start: nan is not a finite number"),
        ("gpr_gmr", "gap_start=0.7", "need gap_start <= gap_end"),
        ("ik_weights", "steps=-1", "option steps: -1 is outside"),
        ("mpc_bimanual_talos", "steps=-1", "option steps: -1 is outside"),
        ("lasa_ds_benchmark", "workers=0", "option workers: 0 is outside [1, 64]"),
        ("viapoint_rl", "updates=-1", "option updates: -1 is outside"),
        ("priority_weights", "updates=-1", "option updates: -1 is outside"),
        ("mpc_bimanual_talos", "solver=cplex", "option solver: unknown QP solver 'cplex'"),
    ],
)
def test_out_of_range_options_one_line_exit_2_nothing_written(problem, option, match, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # the default --out is ./results/PROBLEM
    assert cli.main(["run", problem, "-o", option]) == 2
    errors = [line for line in capsys.readouterr().err.splitlines() if line.startswith("occtrl:")]
    assert len(errors) == 1 and errors[0].startswith("occtrl: error: ") and match in errors[0], errors
    assert list(tmp_path.iterdir()) == []


def test_run_help_lists_the_problem_options():
    p = run("run", "hsmm_lqt_talos", "--help")
    assert p.returncode == 0 and "usage" in p.stdout
    assert "approach_steps (int in [1, 1000]; default 50): IK steps of the min-jerk approach" in p.stdout
    assert "html (bool; default True)" in p.stdout and "R (float in (0, inf); default 0.001)" in p.stdout
    p = run("run", "--help")  # no name: the default problem's options
    assert p.returncode == 0 and "hsmm_lqt_talos" in p.stdout and "n_states (int" in p.stdout


def test_unwritable_output(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert cli.main(["run", "lasa_demos", "--out", str(blocker / "sub")]) == 2


def test_run_writes_artifacts(tmp_path):
    out = tmp_path / "out"
    mask = os.umask(0o022)
    try:
        assert cli.main(["run", "lasa_demos", "--out", str(out), "-o", "n_demos=3"]) == 0
    finally:
        os.umask(mask)
    m = json.loads((out / "metrics.json").read_text())
    assert m["n_demos"] == 3 and m["velocity_fd_rmse_mm_s"] < 1.0
    assert (out / "demos.png").stat().st_size > 10_000
    assert {f.name: f.stat().st_mode & 0o777 for f in out.iterdir()} == {n: 0o644 for n in ("demos.npz", "demos.png", "metrics.json", "run.json")}
    assert json.loads((out / "run.json").read_text())["options"] == {"shape": "Snake", "n_demos": 3}
