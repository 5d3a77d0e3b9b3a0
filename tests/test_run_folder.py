"""An output folder is written all at once: nothing after a failure, never old beside new."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from occtrl.exceptions import OcctrlError
from occtrl.run_folder import MANIFEST, run_folder


def names(folder):
    return sorted(p.name for p in folder.iterdir())


def test_failure_leaves_nothing_not_even_the_parents(tmp_path):
    final = tmp_path / "a" / "b" / "out"
    with pytest.raises(RuntimeError, match="boom"), run_folder(final) as tmp:
        (tmp / "fig.png").write_bytes(b"x")
        raise RuntimeError("boom")
    assert names(tmp_path) == []
    with pytest.raises(KeyboardInterrupt), run_folder(tmp_path / "out"):
        raise KeyboardInterrupt
    assert names(tmp_path) == []


def test_complete_run_replaces_the_previous_one_as_a_whole(tmp_path):
    final = tmp_path / "out"
    with run_folder(final, {"problem": "p"}) as tmp:
        assert tmp.parent == tmp_path and tmp != final and not final.exists()
        (tmp / "old.png").write_bytes(b"1")
        (tmp / "metrics.json").write_text("{}")
    assert names(final) == sorted(["metrics.json", MANIFEST, "old.png"])
    info = json.loads((final / MANIFEST).read_text())
    assert info["problem"] == "p" and info["finished"] >= info["started"]
    with pytest.raises(RuntimeError), run_folder(final) as tmp:  # an interrupted rerun ...
        (tmp / "new.png").write_bytes(b"2")
        raise RuntimeError
    assert names(final) == sorted(["metrics.json", MANIFEST, "old.png"])  # ... keeps the old run whole
    with run_folder(final) as tmp:
        (tmp / "new.png").write_bytes(b"2")
    assert names(final) == sorted([MANIFEST, "new.png"])  # no old metrics.json beside new figures
    assert names(tmp_path) == ["out"]  # no temporary or old siblings left


def test_two_writers_into_one_folder_do_not_mix(tmp_path):
    final = tmp_path / "out"
    with run_folder(final) as slow:
        (slow / "slow.png").write_bytes(b"s")
        with run_folder(final) as fast:  # a second run starts and ends during the first
            (fast / "fast.png").write_bytes(b"f")
        assert names(final) == sorted([MANIFEST, "fast.png"])
    assert names(final) == sorted([MANIFEST, "slow.png"])  # the last to finish, alone
    assert names(tmp_path) == ["out"]


def test_a_folder_that_is_not_a_run_is_never_replaced(tmp_path):
    mine = tmp_path / "documents"
    mine.mkdir()
    (mine / "thesis.tex").write_text("precious")
    with pytest.raises(OcctrlError, match="not a run folder"), run_folder(mine):
        pass
    assert (mine / "thesis.tex").read_text() == "precious" and names(tmp_path) == ["documents"]
    empty = tmp_path / "empty"
    empty.mkdir()
    with run_folder(empty) as tmp:
        (tmp / "a").write_text("")
    assert names(empty) == sorted([MANIFEST, "a"])


def test_ordinary_permissions(tmp_path):
    mask = os.umask(0o022)
    try:
        with run_folder(tmp_path / "out") as tmp:
            (tmp / "metrics.json").write_text("{}")
    finally:
        os.umask(mask)
    out = tmp_path / "out"
    assert out.stat().st_mode & 0o777 == 0o755
    assert (out / "metrics.json").stat().st_mode & 0o777 == 0o644
    assert (out / MANIFEST).stat().st_mode & 0o777 == 0o644


def test_leftovers_of_a_killed_run_are_removed(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True).stdout.strip()
    stale = tmp_path / f".out.tmp-{dead}-abcdef"
    stale.mkdir()
    (stale / "half.png").write_bytes(b"")
    alive = tmp_path / f".out.tmp-{os.getpid()}-abcdef"  # a run of a live process is left alone
    alive.mkdir()
    with run_folder(tmp_path / "out"):
        pass
    assert names(tmp_path) == sorted(["out", alive.name])


def test_unwritable_place_is_one_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OcctrlError, match="cannot write to output folder"), run_folder(blocker / "sub"):
        pass
