"""A Meshcat scene kept in this process: what meshcat's server holds, without a server.

:class:`SceneRecorder` speaks the protocol ``meshcat.Visualizer`` expects of its window
(``send(command)``, ``get_scene()``) and keeps the scene tree exactly as meshcat's server
does (the last object, transform and animation per path; properties in order; ``delete``
removes a subtree), so :meth:`get_scene` returns the page the server's ``get_scene`` would, with its commands
decoded in order (:func:`synchronous_commands`) rather than through ``fetch``.
A viewer that only writes HTML files needs no process, no socket and no port.
"""

from __future__ import annotations

import base64
import os
import re
from typing import Any

import umsgpack
from meshcat.servers.tree import SceneTree, find_node, walk
from meshcat.servers.zmqserver import VIEWER_ROOT

# meshcat's static page feeds each command through ``fetch`` of a data URL: asynchronous,
# so commands may run out of order, and headless Chromium's virtual-time budget sometimes
# never expires while such loads are pending (measured on Talos: 2 of 3 screenshots hung
# past 120 s, the third took 6 s). Decoded in order, synchronously: 5 of 5 in 4-5 s.
_FETCH = re.compile(
    r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]*)"\)\s*'
    r"\.then\(res => res\.arrayBuffer\(\)\)\s*"
    r"\.then\(buffer => viewer\.handle_command_bytearray\(new Uint8Array\(buffer\)\)\);"
)
_DECODE_JS = (
    "function occtrl_b64(s) { const b = atob(s); const a = new Uint8Array(b.length); "
    "for (let i = 0; i < b.length; i++) a[i] = b.charCodeAt(i); return a; }\n"
)
_VIEWER_LINE = 'var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));'


def synchronous_commands(html: str) -> str:
    """Replace meshcat's ``fetch(data URL)`` commands by in-order synchronous decoding
    (unchanged if this meshcat writes its page differently)."""
    if _VIEWER_LINE not in html:
        return html
    out, n = _FETCH.subn(lambda m: f'viewer.handle_command_bytearray(occtrl_b64("{m.group(1)}"));', html)
    if n == 0:
        return html
    return out.replace(_VIEWER_LINE, _VIEWER_LINE + "\n" + _DECODE_JS, 1)

_PAGE = """
<!DOCTYPE html>
<html>
    <head> <meta charset=utf-8> <title>MeshCat</title> </head>
    <body>
        <div id="meshcat-pane">
        </div>
        <script>
            {mainminjs}
        </script>
        <script>
            var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
            {commands}
        </script>
         <style>
            body {{margin: 0; }}
            #meshcat-pane {{
                width: 100vw;
                height: 100vh;
                overflow: hidden;
            }}
        </style>
        <script id="embedded-json"></script>
    </body>
</html>
"""


class SceneRecorder:
    """An in-process stand-in for meshcat's ``ViewerWindow`` (no server)."""

    web_url = None
    server_proc = None
    zmq_socket = None

    def __init__(self) -> None:
        self.tree = SceneTree()

    def send(self, command: Any) -> None:
        """Record a meshcat command object (what ``Visualizer`` sends)."""
        data = command.lower()
        self.record(data["type"], data.get("path", ""), umsgpack.packb(data))

    def record(self, kind: str, path: str, data: bytes) -> None:
        """Record an already packed command (the server's ``handle_zmq``)."""
        parts = [p for p in path.split("/") if p]
        if kind == "set_transform":
            find_node(self.tree, parts).transform = data
        elif kind == "set_object":
            node = find_node(self.tree, parts)
            node.object, node.properties = data, []
        elif kind == "set_property":
            find_node(self.tree, parts).properties.append(data)
        elif kind == "set_animation":
            find_node(self.tree, parts).animation = data
        elif kind == "delete":
            if parts:
                parent = find_node(self.tree, parts[:-1])
                parent.pop(parts[-1], None)
            else:
                self.tree = SceneTree()
        else:
            raise ValueError(f"SceneRecorder: unsupported meshcat command {kind!r}")

    def get_scene(self) -> str:
        """The self-contained page of the scene, as meshcat's server writes it."""
        blobs = []
        for node in walk(self.tree):
            blobs += [b for b in (node.object, *node.properties, node.transform, node.animation) if b is not None]
        with open(os.path.join(VIEWER_ROOT, "main.min.js"), encoding="utf-8") as fh:
            js = fh.read()
        commands = "".join(f'viewer.handle_command_bytearray(occtrl_b64("{base64.b64encode(b).decode()}"));\n' for b in blobs)
        return _PAGE.format(mainminjs=js, commands=_DECODE_JS + commands)

    def connect_zmq(self) -> None:  # part of the window protocol; nothing to connect
        pass


__all__ = ["SceneRecorder", "synchronous_commands"]
