"""Meshcat viewer of an occtrl :class:`~occtrl.robots.Robot`: live, and as one HTML file.

Wraps :class:`pinocchio.visualize.MeshcatVisualizer` (it reads the robot's mesh files) on
a Meshcat scene of its own:

- ``server=True`` (default): a private :class:`~occtrl.viz.meshcat_server.MeshcatServer`
  whose zmq socket and web page listen on ``host`` only (``127.0.0.1`` unless asked), and
  which ends with this process, even if it is killed; the viewer ends it in
  :meth:`MeshcatViewer.close` (also on ``with`` exit and at interpreter exit);
- ``server=False``: no process and no socket, the scene is kept in this process
  (:class:`~occtrl.viz.scene_recorder.SceneRecorder`), for pages written with
  :meth:`MeshcatViewer.save_html`;
- ``zmq_url``: connect to a running server and leave it be.

:meth:`MeshcatViewer.save_html` writes a self-contained animated page: the viewer's
JavaScript, the meshes and the trajectory as keyframes (one ``three.js`` animation track
per body) are all inline, so the file plays offline, in any browser, with no server.
"""

from __future__ import annotations

import contextlib
import io
import re
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from .._validation import as_array, check_finite
from ..exceptions import InputError, OcctrlError
from ..robots.robot import Robot
from .keyframes import animation_command, continuous, quaternions_xyzw
from .scene_recorder import synchronous_commands
from .visual_geometry import visual_model

#: XML namespace identifiers inside three.js (``createElementNS``): names, never fetched.
_NAMESPACE_URIS = ("http://www.w3.org/1999/xhtml", "http://www.w3.org/2000/svg")

_URL = re.compile(r"https?://[^\s\"'<>)]*", re.IGNORECASE)

#: Default colours (0xRRGGBB) of the drawn markers.
TARGET_COLOR = 0xE8762B
COM_COLOR = 0xD62728
PATH_COLOR = 0x1F77B4


def external_urls(html: str) -> list[str]:
    """The http(s) URLs in ``html`` other than XML namespace identifiers (what a browser
    could try to fetch). A self-contained page has none."""
    found = set()
    i = html.find("://")  # a scan for "://" first: 10x faster than the regex over 13 MB
    while i != -1:
        m = _URL.search(html, max(0, i - 5), i + 4096)
        if m is not None and m.start() < i:
            found.add(m.group(0))
        i = html.find("://", i + 3)
    return sorted(found - set(_NAMESPACE_URIS))


class MeshcatViewer:
    """Show a robot in Meshcat: configurations, trajectories, targets, frames, the CoM.

    Args:
        robot: an occtrl robot (``robot.model``; its URDF for the meshes).
        zmq_url: a running Meshcat server's zmq address (``"tcp://127.0.0.1:6000"``) to
            connect to; None starts a private server (or none, see ``server``).
        open: open the viewer page in the system browser.
        collisions: also load the collision geometry (hidden; it doubles the HTML size).
        host: address the private server listens on: ``"127.0.0.1"`` (this machine only)
            or e.g. ``"0.0.0.0"`` to be reachable from other hosts.
        server: False to keep the scene in this process with no server (for
            :meth:`save_html` only: no live page, no port opened).

    Example::

        with MeshcatViewer(robot) as viewer:
            viewer.play(qs, dt=0.01)
            viewer.save_html("motion.html", qs, dt=0.01)
    """

    def __init__(self, robot: Robot, zmq_url: str | None = None, open: bool = False, collisions: bool = False,
                 host: str = "127.0.0.1", server: bool = True) -> None:
        import meshcat
        from pinocchio.visualize import MeshcatVisualizer

        from .meshcat_server import MeshcatServer
        from .scene_recorder import SceneRecorder

        self.robot = robot
        self._closed = True
        self._server = None
        if zmq_url is None and not server:
            window = SceneRecorder()
        else:
            if zmq_url is None:
                self._server = MeshcatServer(host)
                zmq_url = self._server.zmq_url
            with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL
                window = meshcat.visualizer.ViewerWindow(zmq_url=zmq_url, start_server=False, server_args=[])
        self._vis = meshcat.Visualizer(window=window)
        self._closed = False
        self._viz = MeshcatVisualizer(robot.model, robot.collision_model if collisions else None, visual_model(robot))
        self._viz.initViewer(viewer=self._vis, open=open and window.web_url is not None)
        self._root = str(getattr(robot, "name", "robot"))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # geometry types meshcat cannot show
            self._viz.loadViewerModel(rootNodeName=self._root)
        self._skeleton = self._viz.visual_model is None or self._viz.visual_model.ngeoms == 0
        if self._skeleton:
            self._load_skeleton()
        self.q = np.array(robot.q0, dtype=float)
        self.display(self.q)

    # ------------------------------------------------------------------ life cycle
    @property
    def url(self) -> str:
        """Address of the live viewer page.

        Raises:
            OcctrlError: for a viewer made with ``server=False`` (it has no page to serve).
        """
        if self._vis.window.web_url is None:
            raise OcctrlError("this MeshcatViewer has no server (server=False): it only writes HTML pages")
        return self._vis.window.web_url

    @property
    def visualizer(self) -> Any:
        """The underlying ``meshcat.Visualizer`` (to draw anything else)."""
        return self._vis

    @property
    def server(self) -> Any:
        """The private :class:`~occtrl.viz.meshcat_server.MeshcatServer` (None without one)."""
        return self._server

    def close(self) -> None:
        """Close the connection and end the server this viewer started. Idempotent."""
        if self._closed:
            return
        self._closed = True
        socket = getattr(self._vis.window, "zmq_socket", None)
        if socket is not None:
            with contextlib.suppress(Exception):
                socket.close(linger=0)
        if self._server is not None:
            self._server.close()

    def __enter__(self) -> MeshcatViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown: modules may be gone
            pass

    def _check_open(self) -> None:
        if self._closed:
            raise OcctrlError("MeshcatViewer is closed")

    def __repr__(self) -> str:
        state = "closed" if self._closed else (self._vis.window.web_url or "no server")
        return f"MeshcatViewer({self._root!r}, {state})"

    # ------------------------------------------------------------------ configurations
    def _config(self, q: Any, name: str = "q") -> np.ndarray:
        q = as_array(q, name, ndim=1)
        nq = self.robot.model.nq
        if q.shape != (nq,):
            raise InputError(f"{name}: expected shape ({nq},) for {self._root}, got {q.shape}")
        check_finite(q, name)
        return q

    def _trajectory(self, qs: Any) -> np.ndarray:
        qs = as_array(qs, "qs", ndim=2)
        nq = self.robot.model.nq
        if qs.shape[1] != nq or qs.shape[0] == 0:
            raise InputError(f"qs: expected shape (T, {nq}) with T >= 1, got {qs.shape}")
        check_finite(qs, "qs")
        return qs

    def display(self, q: Any) -> None:
        """Show configuration ``q`` (nq,)."""
        self._check_open()
        self.q = self._config(q)
        self._viz.display(self.q)
        if self._skeleton:
            for node, T in self._skeleton_transforms().items():
                self._vis[node].set_transform(T)

    def play(self, qs: Any, dt: float) -> None:
        """Play a trajectory in the live viewer, in real time.

        Args:
            qs: configurations, shape (T, nq).
            dt: time step in seconds (> 0).
        """
        qs = self._trajectory(qs)
        dt = self._dt(dt)
        t0 = time.perf_counter()
        for t, q in enumerate(qs):
            self.display(q)
            lag = t0 + (t + 1) * dt - time.perf_counter()
            if lag > 0:
                time.sleep(lag)

    @staticmethod
    def _dt(dt: float) -> float:
        if not (np.isfinite(dt) and dt > 0):
            raise InputError(f"dt: must be a positive number of seconds, got {dt!r}")
        return float(dt)

    # ------------------------------------------------------------------ markers
    @staticmethod
    def _node(group: str, name: str) -> str:
        if not name or "/" in name:
            raise InputError(f"marker name must be non-empty and without '/', got {name!r}")
        return f"markers/{group}/{name}"

    @staticmethod
    def _pose(pose: Any, what: str) -> np.ndarray:
        """4x4 homogeneous matrix from an SE3, a 4x4 array, or a position (3,)."""
        if isinstance(pose, pin.SE3):
            T = pose.homogeneous
        else:
            a = as_array(pose, what)
            if a.shape == (3,):
                T = np.eye(4)
                T[:3, 3] = a
            elif a.shape == (4, 4):
                T = a
            else:
                raise InputError(f"{what}: expected pinocchio.SE3, (4, 4) or a position (3,), got shape {a.shape}")
        check_finite(np.asarray(T), what)
        return np.array(T, dtype=float)

    def draw_target(self, name: str, target: Any, radius: float = 0.03, color: int = TARGET_COLOR) -> None:
        """A sphere at a target (and axes when it is a pose).

        Args:
            name: marker name (drawing the same name again moves it).
            target: ``pinocchio.SE3``, a (4, 4) matrix or a position (3,) in metres.
            radius: sphere radius in metres.
            color: 0xRRGGBB.
        """
        import meshcat.geometry as mg

        self._check_open()
        is_pose = not (np.ndim(target) == 1)
        T = self._pose(target, f"target {name!r}")
        node = self._node("targets", name)
        self._vis[node + "/sphere"].set_object(mg.Sphere(radius), mg.MeshLambertMaterial(color=color, opacity=0.8))
        if is_pose:
            self._vis[node + "/axes"].set_object(mg.triad(3 * radius))
        self._vis[node].set_transform(T)

    def draw_frame(self, name: str, pose: Any, length: float = 0.1) -> None:
        """Axes (x red, y green, z blue) of a frame.

        Args:
            name: marker name.
            pose: ``pinocchio.SE3`` or a (4, 4) matrix, metres.
            length: axis length in metres.
        """
        import meshcat.geometry as mg

        self._check_open()
        T = self._pose(pose, f"frame {name!r}")
        node = self._node("frames", name)
        self._vis[node].set_object(mg.triad(length))
        self._vis[node].set_transform(T)

    def draw_com(self, p: Any | None = None, radius: float = 0.025, color: int = COM_COLOR) -> None:
        """The centre of mass as a sphere, with a line down to its ground projection.

        Args:
            p: CoM position (3,) in metres; None: the robot's CoM at the displayed ``q``.
            radius: sphere radius in metres.
            color: 0xRRGGBB.
        """
        import meshcat.geometry as mg

        self._check_open()
        p = self.robot.com(self.q) if p is None else as_array(p, "p")
        if np.shape(p) != (3,):
            raise InputError(f"p: expected a position (3,), got shape {np.shape(p)}")
        check_finite(p, "p")
        node = "markers/com"
        self._vis[node + "/sphere"].set_object(mg.Sphere(radius), mg.MeshLambertMaterial(color=color))
        drop = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -p[2]]], dtype=np.float32).T
        self._vis[node + "/drop"].set_object(mg.Line(mg.PointsGeometry(drop), mg.LineBasicMaterial(color=color)))
        T = np.eye(4)
        T[:3, 3] = p
        self._vis[node].set_transform(T)

    def draw_path(self, name: str, points: Any, color: int = PATH_COLOR) -> None:
        """A polyline through points.

        Args:
            name: marker name.
            points: positions in metres, shape (N, 3), N >= 2.
            color: 0xRRGGBB.
        """
        import meshcat.geometry as mg

        self._check_open()
        pts = as_array(points, "points", ndim=2)
        if pts.shape[1] != 3 or pts.shape[0] < 2:
            raise InputError(f"points: expected shape (N, 3) with N >= 2, got {pts.shape}")
        check_finite(pts, "points")
        node = self._node("paths", name)
        geom = mg.PointsGeometry(pts.T.astype(np.float32))
        self._vis[node].set_object(mg.Line(geom, mg.LineBasicMaterial(color=color, linewidth=2)))

    def delete(self, name: str | None = None) -> None:
        """Remove one marker (by name, any kind) or all markers (None)."""
        self._check_open()
        if name is None:
            self._vis["markers"].delete()
            return
        for group in ("targets", "frames", "paths"):
            self._vis[self._node(group, name)].delete()

    # ------------------------------------------------------------------ robots without meshes
    def _load_skeleton(self) -> None:
        """A stick figure (a sphere per joint, a cylinder to each child) for robots whose
        URDF has no visual geometry (``simple_humanoid``)."""
        import meshcat.geometry as mg

        model = self.robot.model
        mat = mg.MeshLambertMaterial(color=0x8C8C8C)
        joint_mat = mg.MeshLambertMaterial(color=0x404040)
        self._bones: list[tuple[int, int, float]] = []
        for j in range(1, model.njoints):
            self._vis[f"{self._root}/skeleton/joint_{j}"].set_object(mg.Sphere(0.03), joint_mat)
            parent = model.parents[j]
            length = float(np.linalg.norm(model.jointPlacements[j].translation))
            if parent > 0 and length > 1e-6:
                self._vis[f"{self._root}/skeleton/bone_{j}"].set_object(mg.Cylinder(length, 0.02), mat)
                self._bones.append((j, parent, length))

    def _skeleton_transforms(self, q: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """World transforms of the skeleton's nodes at ``q`` (default: the displayed one)."""
        data = self._viz.data
        if q is not None:
            pin.forwardKinematics(self.robot.model, data, q)
        out = {}
        for j in range(1, self.robot.model.njoints):
            out[f"{self._root}/skeleton/joint_{j}"] = data.oMi[j].homogeneous
        for j, parent, length in self._bones:
            a, b = data.oMi[parent].translation, data.oMi[j].translation
            y = (b - a) / length  # meshcat cylinders lie along their local y axis
            x = np.cross(y, [0.0, 0.0, 1.0] if abs(y[2]) < 0.9 else [1.0, 0.0, 0.0])
            x /= np.linalg.norm(x)
            T = np.eye(4)
            T[:3, :3] = np.column_stack([x, y, np.cross(x, y)])
            T[:3, 3] = 0.5 * (a + b)
            out[f"{self._root}/skeleton/bone_{j}"] = T
        return out

    # ------------------------------------------------------------------ offline HTML
    def _body_transforms(self, qs: np.ndarray) -> tuple[list[str], np.ndarray]:
        """Viewer nodes and their world transforms (T, B, 4, 4) (mesh scale included) along
        a trajectory."""
        viz = self._viz
        if self._skeleton:
            frames = [self._skeleton_transforms(q) for q in qs]
            nodes = list(frames[0])
            return nodes, np.array([[f[n] for n in nodes] for f in frames])
        vm, vd = viz.visual_model, viz.visual_data
        nodes = [viz.getViewerNodeName(obj, pin.GeometryType.VISUAL) for obj in vm.geometryObjects]
        scale = np.array([np.r_[obj.meshScale, 1.0] for obj in vm.geometryObjects])  # (B, 4)
        out = np.empty((len(qs), len(nodes), 4, 4))
        for t, q in enumerate(qs):
            pin.forwardKinematics(viz.model, viz.data, q)
            pin.updateGeometryPlacements(viz.model, viz.data, vm, vd)
            out[t] = [M.homogeneous for M in vd.oMg]
        return nodes, out * scale[None, :, None, :]  # columns scaled, as pinocchio's viewer does

    def _tracks(self, qs: np.ndarray, com: bool, targets: dict[str, Any] | None) -> dict[str, dict[str, np.ndarray]]:
        """Keyframe tracks ``{node path: {"position", "quaternion"}}`` of a trajectory (T, nq):
        every body, the CoM marker and moving targets (markers drawn if absent)."""
        T = qs.shape[0]
        markers: dict[str, np.ndarray] = {}
        for name, pos in (targets or {}).items():
            pos = as_array(pos, f"targets[{name!r}]", ndim=2)
            if pos.shape != (T, 3):
                raise InputError(f"targets[{name!r}]: expected shape ({T}, 3), got {pos.shape}")
            check_finite(pos, f"targets[{name!r}]")
            markers[self._node("targets", name)] = pos
            self.draw_target(name, pos[0])
        if com:
            markers["markers/com"] = np.stack([self.robot.com(q) for q in qs])
            self.draw_com(markers["markers/com"][0])
        nodes, M = self._body_transforms(qs)
        quat = continuous(quaternions_xyzw(M))
        tracks = {f"/meshcat/{n}": {"position": M[:, b, :3, 3], "quaternion": quat[:, b]} for b, n in enumerate(nodes)}
        tracks.update({f"/meshcat/{n}": {"position": pos} for n, pos in markers.items()})
        return tracks

    def _send_packed(self, kind: str, path: str, data: bytes) -> None:
        window = self._vis.window
        if hasattr(window, "record"):
            window.record(kind, path, data)
        else:  # meshcat's zmq protocol: type, path, msgpack
            window.zmq_socket.send_multipart([kind.encode(), path.encode(), data])
            window.zmq_socket.recv()

    def save_html(
        self,
        path: str | Path,
        qs: Any | None = None,
        dt: float = 0.04,
        loop: bool = True,
        com: bool = False,
        targets: dict[str, Any] | None = None,
    ) -> Path:
        """Write a self-contained HTML page that shows the scene and plays ``qs`` offline.

        Everything the page needs (viewer script, meshes, keyframes) is inline: no server,
        no network. Markers drawn before the call are included.

        Args:
            path: output file (``.html``).
            qs: configurations, shape (T, nq); None: the displayed configuration only.
            dt: time step of ``qs`` in seconds (the page plays in real time).
            loop: repeat the motion forever (else play it once).
            com: animate the CoM marker along the trajectory.
            targets: ``{name: positions (T, 3)}`` moving target markers (metres).

        Returns:
            the path written.

        Raises:
            OcctrlError: if the page would reference an external URL.
        """
        self._check_open()
        path = Path(path)
        if qs is not None:
            qs = self._trajectory(qs)
            tracks = self._tracks(qs, com, targets)
            self.display(qs[0])  # static transforms carry the mesh scales the keyframes keep
            command = animation_command(tracks, fps=1.0 / self._dt(dt), repetitions=(2**31 - 1) if loop else 1)
            self._send_packed("set_animation", "", command)
        html = synchronous_commands(self._vis.static_html())  # a no-op on SceneRecorder's page
        bad = external_urls(html)
        if bad:
            raise OcctrlError(f"save_html: the page would load external resources: {bad[:3]}")
        path.write_text(html, encoding="utf-8")
        return path


__all__ = ["MeshcatViewer", "external_urls"]
