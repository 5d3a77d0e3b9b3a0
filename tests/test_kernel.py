"""The compiled-kernel cache: only verified files of this user are loaded, bad ones are
rebuilt, the compiler is bounded, and the numpy fallback says so once and agrees."""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import stat
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pytest

from occtrl import _kernel
from occtrl.control import Integrator, Reference, lqt
from occtrl.exceptions import KernelWarning

pytestmark = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler")

SOURCE = "double occtrl_test_add(double a, double b) { return a + b; }\n"


def declare(lib):
    lib.occtrl_test_add.restype = ctypes.c_double
    lib.occtrl_test_add.argtypes = [ctypes.c_double, ctypes.c_double]


def self_test(lib):
    return lib.occtrl_test_add(1.0, 2.0) == 3.0


@pytest.fixture
def fresh(monkeypatch, tmp_path):
    """No kernel loaded yet in this process, a cache of our own, the default compiler."""
    monkeypatch.setattr(_kernel, "_loaded", {})
    monkeypatch.delenv("OCCTRL_NO_KERNEL", raising=False)
    monkeypatch.delenv("CC", raising=False)
    cache = tmp_path / "cache"
    monkeypatch.setenv("OCCTRL_CACHE_DIR", str(cache))
    return cache


def compile_lib(tmp_path: Path, name: str, code: str) -> Path:
    src = tmp_path / f"{name}.c"
    src.write_text(code)
    out = tmp_path / f"{name}.so"
    subprocess.run([*_kernel.compiler(), "-shared", "-fPIC", "-o", str(out), str(src)], check=True, capture_output=True, timeout=60)
    return out


def planted(tmp_path: Path, marker: Path, result: str = "a + b") -> Path:
    """A library with the right symbol whose constructor leaves a marker file when loaded."""
    code = (
        "#include <stdio.h>\n"
        f'__attribute__((constructor)) static void planted(void) {{ FILE *f = fopen("{marker}", "w"); if (f) fclose(f); }}\n'
        f"double occtrl_test_add(double a, double b) {{ return {result}; }}\n"
    )
    return compile_lib(tmp_path, "planted", code)


def expected_path(cache: Path) -> Path:
    return cache / _kernel.library_name("testadd", SOURCE, _kernel.compiler())


def place(cache: Path, lib_file: Path, digest: str | None) -> Path:
    cache.mkdir(mode=0o700, parents=True, exist_ok=True)
    dest = expected_path(cache)
    shutil.copy(lib_file, dest)
    if digest is not None:
        dest.with_name(dest.name + ".sha256").write_text(digest + "\n")
    return dest


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def load():
    return _kernel.load("testadd", SOURCE, declare, self_test)


def test_cache_is_private_and_reused(fresh):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        lib = load()
    assert lib is not None and lib.occtrl_test_add(2.0, 5.0) == 7.0
    assert stat.S_IMODE(os.stat(fresh).st_mode) == 0o700
    path = expected_path(fresh)
    assert path.with_name(path.name + ".sha256").read_text().strip() == sha(path)
    mtime = path.stat().st_mtime_ns
    _kernel._loaded.clear()
    assert load() is not None and path.stat().st_mtime_ns == mtime  # loaded, not rebuilt


@pytest.mark.parametrize("digest", [None, "0" * 64])
def test_planted_file_without_a_matching_digest_is_not_loaded(fresh, tmp_path, digest):
    marker = tmp_path / "marker"
    dest = place(fresh, planted(tmp_path, marker), digest)
    lib = load()
    assert not marker.exists()  # its constructor never ran
    assert lib is not None and lib.occtrl_test_add(1.0, 1.0) == 2.0
    assert dest.with_name(dest.name + ".sha256").read_text().strip() == sha(dest)  # replaced by our build


def test_cache_writable_by_others_is_not_used(fresh, tmp_path):
    marker = tmp_path / "marker"
    lib_file = planted(tmp_path, marker)
    dest = place(fresh, lib_file, sha(lib_file))  # a planted file with a matching digest
    os.chmod(fresh, 0o777)
    with pytest.warns(KernelWarning, match="writable by other users"):
        lib = load()
    assert not marker.exists() and lib is not None and lib.occtrl_test_add(1.0, 2.0) == 3.0
    assert sha(dest) == sha(lib_file)  # the folder was not written to either


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0, reason="changing a folder's owner needs root")
def test_cache_owned_by_another_user_is_not_used(fresh, tmp_path):
    marker = tmp_path / "marker"
    lib_file = planted(tmp_path, marker)
    place(fresh, lib_file, sha(lib_file))
    os.chown(fresh, 65534, 65534)
    with pytest.warns(KernelWarning, match="owned by uid 65534"):
        lib = load()
    assert not marker.exists() and lib is not None


def test_readable_cache_is_tightened_to_0700(fresh):
    fresh.mkdir(mode=0o755)
    os.chmod(fresh, 0o755)
    assert load() is not None
    assert stat.S_IMODE(os.stat(fresh).st_mode) == 0o700


@pytest.mark.parametrize(
    "kind",
    ["garbage", "no symbol", "wrong numbers"],
)
def test_bad_file_with_its_digest_is_rebuilt(fresh, tmp_path, kind):
    if kind == "garbage":
        bad = tmp_path / "bad.so"
        bad.write_bytes(b"\x7fELF this is not a library" * 10)
    elif kind == "no symbol":
        bad = compile_lib(tmp_path, "other", "double other(double a) { return a; }\n")
    else:
        bad = planted(tmp_path, tmp_path / "marker_wrong", result="a + b + 1.0")
    dest = place(fresh, bad, sha(bad))
    lib = load()
    assert lib is not None and lib.occtrl_test_add(1.0, 2.0) == 3.0
    assert sha(dest) != sha(bad) and dest.with_name(dest.name + ".sha256").read_text().strip() == sha(dest)


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
def test_cc_with_flags_is_split(fresh, monkeypatch):
    monkeypatch.setenv("CC", "gcc -O2")
    assert _kernel.compiler() == [shutil.which("gcc"), "-O2"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert load() is not None
    assert expected_path(fresh).exists()  # named by a hash that includes -O2
    assert _kernel.library_name("testadd", SOURCE, [shutil.which("gcc")]) != expected_path(fresh).name


def test_hanging_compiler_is_killed(fresh, monkeypatch, tmp_path):
    pidfile = tmp_path / "pid"
    cc = tmp_path / "slowcc"
    cc.write_text(f"#!/bin/sh\necho $$ > {pidfile}\nexec sleep 60\n")
    cc.chmod(0o755)
    monkeypatch.setenv("CC", str(cc))
    monkeypatch.setattr(_kernel, "COMPILE_TIMEOUT", 0.5)
    with pytest.warns(KernelWarning, match="did not finish within 0.5 s"):
        assert load() is None
    pid = int(pidfile.read_text())
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)


def test_no_home_folder_builds_privately_for_the_process(fresh, monkeypatch, tmp_path):
    for var in ("OCCTRL_CACHE_DIR", "XDG_CACHE_HOME"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setenv("HOME", "/")
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr("tempfile.tempdir", str(scratch))
    assert _kernel.cache_dir() is None
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        lib = load()
    assert lib is not None and lib.occtrl_test_add(1.0, 2.0) == 3.0
    assert list(scratch.iterdir()) == []  # nothing left at a shared, predictable path


def test_no_compiler_warns_once_and_gives_the_same_numbers(fresh, monkeypatch):
    rng = np.random.default_rng(0)
    system = Integrator(dim=2, order=2, dt=0.01)
    L = rng.normal(size=(60, 4, 4))
    ref = Reference(rng.normal(size=(60, 4)), L @ np.swapaxes(L, 1, 2))
    compiled = lqt(system, ref, R=1e-3, x0=np.ones(4))
    assert compiled.backend == "c"
    monkeypatch.setattr(_kernel, "_loaded", {})
    monkeypatch.setenv("CC", "/nonexistent/cc")
    with pytest.warns(KernelWarning, match="nonexistent.*numpy"):
        fallback = lqt(system, ref, R=1e-3, x0=np.ones(4))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # said once per process
        again = lqt(system, ref, R=1e-3, x0=np.ones(4), method="augmented")
    assert fallback.backend == "numpy" and again.backend == "numpy"
    for name in ("x", "u", "K", "k", "P", "p"):
        a, b = getattr(fallback, name), getattr(compiled, name)
        np.testing.assert_allclose(a, b, rtol=1e-11, atol=1e-11 * np.abs(b).max(), err_msg=name)


def test_disabled_kernel_is_silent(fresh, monkeypatch):
    monkeypatch.setenv("OCCTRL_NO_KERNEL", "1")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert load() is None
