"""A Meshcat server that listens on one address and ends with the process that started it.

meshcat's own launcher (``meshcat.Visualizer()``) starts ``meshcat.servers.zmqserver``,
whose web page listens on every interface (``0.0.0.0`` and ``[::]``) whatever it prints,
in a new session that outlives its parent when the parent is killed. :class:`MeshcatServer`
starts the same server (``python -m occtrl.viz.meshcat_server``) with both its zmq socket
and its web page bound to ``host`` only (default ``127.0.0.1``), and keeps the write end of
a pipe the server watches on its standard input: when the parent ends, however it ends
(even ``SIGKILL``), the pipe closes and the server stops.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import selectors
import subprocess
import sys
import tempfile
import time
import weakref

from ..exceptions import OcctrlError

#: Seconds to wait for the server to report its addresses.
START_TIMEOUT = 30.0


def _end(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(timeout=10)
    for stream in (proc.stdin, proc.stdout, proc.stderr):
        with contextlib.suppress(Exception):
            stream.close()


class MeshcatServer:
    """A private Meshcat server process.

    Args:
        host: address of the zmq socket and of the web page (``"127.0.0.1"``: this machine
            only; ``"0.0.0.0"``: every interface, reachable from other hosts).

    Attributes:
        zmq_url, web_url: the addresses it reports.
        proc: the server process.
    """

    def __init__(self, host: str = "127.0.0.1") -> None:
        cmd = [sys.executable, "-u", "-m", "occtrl.viz.meshcat_server", "--host", host]
        self._log = tempfile.TemporaryFile()  # its messages (a file never fills up as a pipe does)
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._log)
        self._finalizer = weakref.finalize(self, _end, self.proc)  # also at interpreter exit
        urls = self._read_urls()
        self.zmq_url, self.web_url = urls["zmq_url"], urls["web_url"]

    def _read_urls(self) -> dict[str, str]:
        urls: dict[str, str] = {}
        text = b""
        fd = self.proc.stdout.fileno()
        deadline = time.monotonic() + START_TIMEOUT
        with selectors.DefaultSelector() as sel:
            sel.register(fd, selectors.EVENT_READ)
            while len(urls) < 2:
                if not sel.select(timeout=max(0.0, deadline - time.monotonic())):
                    self.close()
                    raise OcctrlError(f"the Meshcat server did not start within {START_TIMEOUT:g} s")
                chunk = os.read(fd, 4096)  # raw reads: a buffered readline could hold a line back
                if not chunk:
                    self._log.seek(0)
                    err = self._log.read().decode("utf-8", "replace").strip().splitlines()
                    self.close()
                    raise OcctrlError(f"the Meshcat server exited at start: {err[-1] if err else 'no message'}")
                *lines, text = (text + chunk).split(b"\n")  # complete lines; the rest waits
                for line in lines:
                    key, _, value = line.decode("utf-8", "replace").strip().partition("=")
                    if key in ("zmq_url", "web_url"):
                        urls[key] = value
        return urls

    def close(self) -> None:
        """End the server (idempotent)."""
        self._finalizer()
        self._log.close()

    @property
    def alive(self) -> bool:
        return self.proc.poll() is None


def main(argv: list[str] | None = None) -> None:
    """Run the server: ``python -m occtrl.viz.meshcat_server --host 127.0.0.1``; stops when
    its standard input closes (the parent's end of the watchdog pipe)."""
    ap = argparse.ArgumentParser(description="Meshcat server bound to one address")
    ap.add_argument("--host", default="127.0.0.1")
    host = ap.parse_args(argv).host

    import tornado.ioloop
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class Bridge(ZMQWebSocketBridge):
        def make_app(self):  # the web page on `host` only (meshcat listens on all interfaces)
            app = super().make_app()
            listen = app.listen
            app.listen = lambda port, **kw: listen(port, address=host, **kw)
            return app

    bridge = Bridge(host=host)
    print(f"zmq_url={bridge.zmq_url}\nweb_url={bridge.web_url}", flush=True)
    loop = tornado.ioloop.IOLoop.current()
    loop.add_handler(sys.stdin.fileno(), lambda fd, events: loop.stop(), tornado.ioloop.IOLoop.READ | tornado.ioloop.IOLoop.ERROR)
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()


if __name__ == "__main__":
    main()
