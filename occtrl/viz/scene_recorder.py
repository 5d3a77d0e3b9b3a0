"""A Meshcat scene kept in this process: what meshcat's server holds, without a server.

:class:`SceneRecorder` speaks the protocol ``meshcat.Visualizer`` expects of its window
(``send(command)``, ``get_scene()``) and keeps the scene tree exactly as meshcat's server
does (the last object, transform and animation per path; properties in order; ``delete``
removes a subtree), so :meth:`get_scene` returns the page the server's ``get_scene`` would.
A viewer that only writes HTML files needs no process, no socket and no port.
"""

from __future__ import annotations

import os
from typing import Any

import umsgpack
from meshcat.servers.tree import SceneTree, find_node, walk
from meshcat.servers.zmqserver import VIEWER_ROOT, create_command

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
        return _PAGE.format(mainminjs=js, commands="".join(create_command(b) for b in blobs))

    def connect_zmq(self) -> None:  # part of the window protocol; nothing to connect
        pass


__all__ = ["SceneRecorder"]
