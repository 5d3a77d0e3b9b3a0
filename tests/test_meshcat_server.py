"""The private Meshcat server: loopback only unless asked, and it ends with its parent."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

from occtrl.viz.meshcat_server import MeshcatServer

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="reads listening sockets from /proc (Linux)")


def listening(pid: int) -> set[tuple[str, int]]:
    """(address, port) of the TCP sockets process ``pid`` listens on, from /proc."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        target = os.readlink(fd)
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    out = set()
    for table, width in (("tcp", 8), ("tcp6", 32)):
        for line in Path(f"/proc/{pid}/net/{table}").read_text().splitlines()[1:]:
            f = line.split()
            if f[3] == "0A" and f[9] in inodes:  # 0A: LISTEN
                addr, port = f[1].split(":")
                if width == 8:
                    host = ".".join(str(int(addr[i : i + 2], 16)) for i in (6, 4, 2, 0))
                else:
                    host = "::" if set(addr) == {"0"} else addr
                out.add((host, int(port, 16)))
    return out


def test_listens_on_loopback_only_and_serves_the_page():
    server = MeshcatServer()
    try:
        socks = listening(server.proc.pid)
        web_port = int(server.web_url.rsplit(":", 1)[1].split("/")[0])
        zmq_port = int(server.zmq_url.rsplit(":", 1)[1])
        assert socks == {("127.0.0.1", web_port), ("127.0.0.1", zmq_port)}, socks  # no 0.0.0.0, no [::]
        with urllib.request.urlopen(server.web_url, timeout=10) as page:
            assert page.status == 200 and b"meshcat" in page.read().lower()
    finally:
        server.close()
    assert server.proc.poll() is not None


def test_other_hosts_only_when_asked():
    server = MeshcatServer(host="0.0.0.0")
    try:
        assert {h for h, _ in listening(server.proc.pid)} == {"0.0.0.0"}
    finally:
        server.close()


def ended(pid: int, timeout: float = 15.0) -> bool:
    """Whether process ``pid`` ends (or is a zombie waiting for init) within ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        status = Path(f"/proc/{pid}/status")
        try:
            if "State:\tZ" in status.read_text():
                return True
        except FileNotFoundError:
            return True
        time.sleep(0.1)
    return False


def test_the_server_ends_when_its_parent_is_killed():
    code = "from occtrl.viz.meshcat_server import MeshcatServer; s = MeshcatServer(); print(s.proc.pid, flush=True); import time; time.sleep(120)"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    parent = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, env=env, cwd=ROOT)
    try:
        server_pid = int(parent.stdout.readline())
        assert not ended(server_pid, timeout=0.5)
        parent.send_signal(signal.SIGKILL)  # no cleanup code runs in the parent
        parent.wait(timeout=10)
        assert ended(server_pid), f"the orphaned server {server_pid} still runs"
    finally:
        if parent.poll() is None:
            parent.kill()
        parent.stdout.close()


def test_occtrl_view_serves_on_loopback_and_its_server_dies_with_it():
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    view = subprocess.Popen([sys.executable, "-m", "occtrl", "view", "simple_humanoid"], stdout=subprocess.PIPE, text=True, env=env, cwd=ROOT)
    try:
        line = view.stdout.readline()
        assert line.startswith("Meshcat viewer: http://127.0.0.1:"), line
        (server_pid,) = [int(p) for p in Path(f"/proc/{view.pid}/task/{view.pid}/children").read_text().split()]
        assert {h for h, _ in listening(server_pid)} == {"127.0.0.1"}
        view.send_signal(signal.SIGKILL)
        view.wait(timeout=10)
        assert ended(server_pid), f"the viewer's server {server_pid} outlived occtrl view"
    finally:
        if view.poll() is None:
            view.kill()
        view.stdout.close()
