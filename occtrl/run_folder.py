"""An output folder written all at once: a run writes into a temporary sibling that is moved
into place only when the run completes.

Guarantees (tested in ``tests/test_run_folder.py``):

- a run that fails or is interrupted leaves nothing behind: not the folder, not the parents
  it created (a killed process leaves a hidden ``.NAME.tmp-PID-*`` sibling, removed by the
  next run into the same place once that process is gone);
- a complete run replaces the previous one as a whole: old files never sit beside new ones;
  two runs into the same folder each write their own sibling, and the folder holds the files
  of exactly one of them (the last to finish);
- files and folders get ordinary permissions (``0o777`` and ``0o666`` less the umask);
- an existing folder is replaced only if it is empty or is itself a run folder (holds
  ``run.json``): ``--out ~/Documents`` is refused, never emptied.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import shutil
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .exceptions import OcctrlError

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: swaps are not serialized
    fcntl = None

#: The file that marks a folder as a complete run (problem, options, times, version).
MANIFEST = "run.json"


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _make_parents(folder: Path) -> list[Path]:
    """mkdir -p of ``folder``; returns the folders created (deepest last)."""
    made: list[Path] = []
    missing = [p for p in (folder, *folder.parents) if not p.exists()][::-1]
    for p in missing:
        try:
            p.mkdir()
        except FileExistsError:
            continue
        made.append(p)
    return made


def _remove_stale(parent: Path, name: str) -> None:
    """Remove temporary siblings left by processes that no longer run."""
    for p in parent.glob(f".{name}.tmp-*"):
        try:
            pid = int(p.name.rsplit(".tmp-", 1)[1].split("-", 1)[0])
        except ValueError:
            continue
        if not _pid_alive(pid):
            shutil.rmtree(p, ignore_errors=True)


def _replaceable(final: Path) -> bool:
    if not final.exists():
        return True
    if not final.is_dir() or final.is_symlink():
        return False
    return (final / MANIFEST).is_file() or not any(final.iterdir())


@contextlib.contextmanager
def _swap_lock(parent: Path, name: str) -> Iterator[None]:
    """Serialize the swaps of concurrent runs into ``parent/name`` (the runs themselves
    proceed in parallel). The lock file is removed by whoever holds it last."""
    if fcntl is None:  # pragma: no cover
        yield
        return
    lock = parent / f".{name}.lock"
    while True:
        fd = os.open(lock, os.O_CREAT | os.O_RDWR, 0o666)
        fcntl.flock(fd, fcntl.LOCK_EX)
        try:
            same = os.fstat(fd).st_ino == os.stat(lock).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # another holder removed the file while we waited: lock the new one
    try:
        yield
    finally:
        with contextlib.suppress(FileNotFoundError):
            lock.unlink()
        os.close(fd)


def _install(tmp: Path, final: Path) -> None:
    """Move ``tmp`` to ``final``, replacing a previous run there."""
    with _swap_lock(final.parent, final.name):
        if not _replaceable(final):
            raise OcctrlError(f"output folder {final} was changed during the run and is not a run folder; the new run is in {tmp}")
        old = None
        if final.exists():
            old = final.with_name(f".{final.name}.old-{os.getpid()}-{secrets.token_hex(3)}")
            os.rename(final, old)
        try:
            os.rename(tmp, final)
        except OSError:
            if old is not None:
                os.rename(old, final)  # put the previous run back
            raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


@contextlib.contextmanager
def run_folder(final: str | Path, manifest: dict[str, Any] | None = None) -> Iterator[Path]:
    """Context manager: yields an empty temporary folder beside ``final``; when the block
    completes, writes :data:`MANIFEST` (``manifest`` plus start and end times) and moves the
    folder to ``final``. On an exception, removes it (and the parents it created).

    Raises:
        OcctrlError: if ``final`` exists and is neither empty nor a run folder, or cannot
            be created (an unwritable place).
    """
    final = Path(os.path.abspath(final))
    if not _replaceable(final):
        raise OcctrlError(f"output folder {final} exists and is not a run folder (no {MANIFEST}); choose another --out or empty it")
    made: list[Path] = []
    tmp: Path | None = None
    try:
        try:
            made = _make_parents(final.parent)
            _remove_stale(final.parent, final.name)
            tmp = _make_tmp(final)
        except OSError as exc:
            raise OcctrlError(f"cannot write to output folder {final}: {exc.strerror or exc}") from None
        started = time.time()
        yield tmp
        info = {**(manifest or {}), "started": started, "finished": time.time()}
        (tmp / MANIFEST).write_text(json.dumps(info, indent=2, sort_keys=True, default=str) + "\n")
        _install(tmp, final)
        tmp = None
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        if tmp is not None or not final.exists():
            for p in reversed(made):
                with contextlib.suppress(OSError):
                    p.rmdir()  # only if still empty


def _make_tmp(final: Path) -> Path:
    for _ in range(100):
        tmp = final.with_name(f".{final.name}.tmp-{os.getpid()}-{secrets.token_hex(3)}")
        try:
            tmp.mkdir(0o777)  # the umask applies: ordinary permissions
            return tmp
        except FileExistsError:
            continue
    raise OcctrlError(f"cannot create a temporary folder beside {final}")


__all__ = ["MANIFEST", "run_folder"]
