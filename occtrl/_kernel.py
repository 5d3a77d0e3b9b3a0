"""Compiled C kernels: built once per user with the system C compiler, cached, verified, loaded.

A kernel is a small C source string (e.g. the Riccati loop of :mod:`occtrl.control._riccati`,
the explicit-duration recursion of :mod:`occtrl.models.hsmm`). The first
process that needs it compiles it into a private per-user cache; later processes load the
cached library after checking it. When that is not possible the caller's numpy code runs
instead, and one :class:`~occtrl.exceptions.KernelWarning` per kernel and process says why.

Trust model. Loading a shared library runs its code, so only files this user built are
loaded:

- the cache folder (``$OCCTRL_CACHE_DIR``, else ``$XDG_CACHE_HOME/occtrl/kernels``, else
  ``~/.cache/occtrl/kernels``) must be owned by this user and writable by nobody else (it
  is created 0700 and tightened to 0700 when merely readable by others), and no folder
  above it may be replaceable by another user (owned by this user or root, not writable by
  others unless sticky, as OpenSSH checks ``~/.ssh``). A folder that fails is not used: the
  kernel is then compiled in a fresh private temporary folder for this process only.
  Without a home folder the same happens (never a fixed shared path in ``/tmp``).
- a library is named by a hash of the source, the compiler command (``$CC``, split as a
  shell would, or the first of ``cc``, ``gcc``, ``clang`` on ``PATH``), the flags and the
  platform, and stored with the SHA-256 of its bytes beside it (``<name>.so.sha256``); a
  file whose bytes do not match, that does not load, lacks a symbol or fails the kernel's
  self-test (its numbers against the numpy code) is rebuilt. A fresh build is loaded and
  self-tested in a private build folder before it is moved into the cache.
- the compiler runs at most :data:`COMPILE_TIMEOUT` seconds (its process group is killed
  after that).

The checks guard against other users and against corrupt or stale files; someone who can
write this user's files can also change the installed Python code. ``OCCTRL_NO_KERNEL=1``
disables the kernels silently.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import os
import platform
import shlex
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path

from .exceptions import KernelWarning

#: Flags passed after the user's ``$CC`` words (later flags win for gcc and clang).
CFLAGS = ("-O3", "-shared", "-fPIC")
#: Seconds the compiler may run before it is killed and the numpy code is used.
COMPILE_TIMEOUT = 30.0
_SUFFIX = ".dll" if sys.platform == "win32" else ".so"
_loaded: dict[str, ctypes.CDLL | None] = {}


class KernelUnavailable(Exception):
    """Why a kernel cannot be used (internal: turned into one :class:`KernelWarning`)."""


Declare = Callable[[ctypes.CDLL], None]
SelfTest = Callable[[ctypes.CDLL], bool]


def load(name: str, source: str, declare: Declare, self_test: SelfTest) -> ctypes.CDLL | None:
    """The compiled kernel ``name`` (built and cached on first use), or None for numpy.

    Args:
        name: file stem of the library (``"riccati"``).
        source: its C source.
        declare: sets ``restype``/``argtypes`` of the symbols (a missing symbol raises
            AttributeError, which marks the library as bad).
        self_test: True when the library's numbers match the numpy code on a small case.

    Returns:
        The loaded library, or None (after one :class:`KernelWarning` per process and
        kernel unless ``OCCTRL_NO_KERNEL`` is set).
    """
    if name in _loaded:
        return _loaded[name]
    lib = None
    if not os.environ.get("OCCTRL_NO_KERNEL"):
        try:
            lib = _load_or_build(name, source, declare, self_test)
        except KernelUnavailable as exc:
            warnings.warn(
                f"occtrl: the compiled {name} kernel is not available ({exc}); using the numpy implementation (same results, slower)",
                KernelWarning,
                stacklevel=3,
            )
    _loaded[name] = lib
    return lib


def compiler() -> list[str]:
    """The compiler command: ``$CC`` split with shell rules (``CC="gcc -O2"``), its first
    word resolved on ``PATH``; else ``cc``, ``gcc`` or ``clang``."""
    cc = os.environ.get("CC", "").strip()
    if cc:
        try:
            argv = shlex.split(cc)
        except ValueError as exc:
            raise KernelUnavailable(f"CC={cc!r} cannot be split into words ({exc})") from None
        exe = shutil.which(argv[0])
        if exe is None:
            raise KernelUnavailable(f"CC={cc!r}: {argv[0]!r} is not an executable on PATH")
        return [exe, *argv[1:]]
    for candidate in ("cc", "gcc", "clang"):
        exe = shutil.which(candidate)
        if exe is not None:
            return [exe]
    raise KernelUnavailable("no C compiler (cc, gcc or clang) on PATH; set CC")


def library_name(name: str, source: str, cc: list[str]) -> str:
    """File name of the library: a hash of source, compiler command, flags and platform."""
    key = json.dumps([source, cc, list(CFLAGS), sys.platform, platform.machine()])
    return f"{name}_{hashlib.sha256(key.encode()).hexdigest()[:24]}{_SUFFIX}"


def cache_dir() -> Path | None:
    """Where kernels are cached (see the module docstring), or None without a home folder."""
    env = os.environ.get("OCCTRL_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    if xdg and os.path.isabs(xdg):
        return Path(xdg) / "occtrl" / "kernels"
    try:
        home = Path.home()
    except (RuntimeError, KeyError):  # no HOME and no passwd entry
        return None
    if not home.is_absolute() or str(home) in ("", "/"):
        return None
    return home / ".cache" / "occtrl" / "kernels"


def _load_or_build(name: str, source: str, declare: Declare, self_test: SelfTest) -> ctypes.CDLL:
    cc = compiler()
    root = cache_dir()
    note = "" if root is not None else "no home folder for a cache"
    if root is not None:
        try:
            private_dir(root)
        except (OSError, KernelUnavailable) as exc:
            note, root = f"kernel cache not used: {exc}", None
    if root is None:  # compile for this process only, in a fresh private folder
        lib = _build(name, source, cc, None, declare, self_test)
        if note.startswith("kernel cache"):
            warnings.warn(f"occtrl: {note}; the {name} kernel was compiled for this process only", KernelWarning, stacklevel=4)
        return lib
    path = root / library_name(name, source, cc)
    lib = _load_verified(path, declare, self_test)
    return lib if lib is not None else _build(name, source, cc, path, declare, self_test)


def private_dir(path: Path) -> None:
    """Create ``path`` (0700) if needed and check that only this user can change it.

    Raises:
        KernelUnavailable: naming the folder and the owner or mode that fails.
    """
    path.mkdir(mode=0o700, parents=True, exist_ok=True)
    real = Path(os.path.realpath(path))
    st = os.stat(real)
    if not stat.S_ISDIR(st.st_mode):
        raise KernelUnavailable(f"{real} is not a folder")
    uid = os.getuid() if hasattr(os, "getuid") else None
    if uid is None:  # no POSIX ownership (Windows): the user profile folder is private
        return
    if st.st_uid != uid:
        raise KernelUnavailable(f"{real} is owned by uid {st.st_uid}, not by this user (uid {uid})")
    if st.st_mode & 0o022:
        raise KernelUnavailable(f"{real} is writable by other users (mode {stat.S_IMODE(st.st_mode):o})")
    if st.st_mode & 0o077:
        os.chmod(real, 0o700)
    for parent in real.parents:
        ps = os.stat(parent)
        if ps.st_uid not in (uid, 0) or (ps.st_mode & 0o022 and not ps.st_mode & stat.S_ISVTX):
            raise KernelUnavailable(
                f"{parent} could be replaced by another user (owner uid {ps.st_uid}, mode {stat.S_IMODE(ps.st_mode):o})"
            )


def _read_own(path: Path) -> bytes:
    """Bytes of a regular file owned by this user and writable by nobody else (no symlink)."""
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode) or st.st_mode & 0o022 or (hasattr(os, "getuid") and st.st_uid != os.getuid()):
            raise OSError(f"{path} is not a private regular file of this user")
        with os.fdopen(fd, "rb", closefd=False) as f:
            return f.read()
    finally:
        os.close(fd)


def _load_verified(path: Path, declare: Declare, self_test: SelfTest) -> ctypes.CDLL | None:
    """The cached library if its bytes match its recorded SHA-256 and it passes; else None."""
    try:
        data = _read_own(path)
        expected = _read_own(path.with_name(path.name + ".sha256")).decode("ascii").strip()
    except (OSError, UnicodeError):  # missing, not ours, unreadable: rebuild
        return None
    if hashlib.sha256(data).hexdigest() != expected:
        return None
    lib, _ = _open(path, declare, self_test)
    return lib


def _open(path: Path, declare: Declare, self_test: SelfTest) -> tuple[ctypes.CDLL | None, str]:
    """Load, declare the symbols and self-test; ``(None, why)`` on any failure."""
    try:
        lib = ctypes.CDLL(str(path))
        declare(lib)
        ok = bool(self_test(lib))
    except (OSError, AttributeError) as exc:
        return None, f"the library does not load ({exc})"
    return (lib, "") if ok else (None, "the library's numbers differ from the numpy implementation")


def _build(name: str, source: str, cc: list[str], dest: Path | None, declare: Declare, self_test: SelfTest) -> ctypes.CDLL:
    """Compile in a private folder (inside the cache, or a fresh temporary one), load and
    self-test there, then move the library and its digest to ``dest`` (when given)."""
    parent = None if dest is None else dest.parent
    with tempfile.TemporaryDirectory(prefix=f".{name}-build-", dir=parent, ignore_cleanup_errors=True) as tmp:
        src, out = Path(tmp) / f"{name}.c", Path(tmp) / f"{name}{_SUFFIX}"
        src.write_text(source)
        _compile([*cc, *CFLAGS, "-o", str(out), str(src), "-lm"])
        lib, why = _open(out, declare, self_test)  # loaded from its private build path
        if lib is None:
            raise KernelUnavailable(f"a fresh build with {cc[0]}: {why}")
        if dest is not None:
            digest = Path(tmp) / "digest"
            digest.write_text(hashlib.sha256(out.read_bytes()).hexdigest() + "\n")
            os.chmod(out, 0o700)
            os.replace(out, dest)  # atomic; a reader between the two sees a mismatch and rebuilds
            os.replace(digest, dest.with_name(dest.name + ".sha256"))
        return lib


def _compile(argv: list[str]) -> None:
    """Run the compiler with a bounded wait; its whole process group is killed on timeout."""
    posix = os.name == "posix"
    try:
        proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=posix)
    except OSError as exc:
        raise KernelUnavailable(f"cannot run {argv[0]} ({exc})") from None
    try:
        _, err = proc.communicate(timeout=COMPILE_TIMEOUT)
    except subprocess.TimeoutExpired:
        try:
            os.killpg(proc.pid, signal.SIGKILL) if posix else proc.kill()
        except OSError:
            pass
        try:
            proc.communicate(timeout=5.0)
        except subprocess.TimeoutExpired:
            pass
        raise KernelUnavailable(f"{argv[0]} did not finish within {COMPILE_TIMEOUT:g} s") from None
    if proc.returncode != 0:
        last = err.decode(errors="replace").strip().splitlines()[-1:] or [""]
        raise KernelUnavailable(f"{shlex.join(argv[:1])} failed with exit status {proc.returncode}: {last[0][:200]}")
