"""Meshcat viewer of an occtrl :class:`~occtrl.robots.Robot`: live, and as one HTML file.

Wraps :class:`pinocchio.visualize.MeshcatVisualizer` (it loads the robot's meshes) on a
Meshcat server of its own: ``meshcat.Visualizer()`` starts one as a subprocess, with zmq
and the web page on 127.0.0.1 (ports 6000 and 7000, or the next free ones). The viewer
owns that process and ends it in :meth:`MeshcatViewer.close` (also on ``with`` exit and
at interpreter exit); with ``zmq_url`` it connects to a running server and leaves it be.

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
    return sorted({u for u in _URL.findall(html) if u not in _NAMESPACE_URIS})


def _quaternion_xyzw(T: np.ndarray) -> list[float]:
    """Rotation part of a (possibly scaled or mirrored) homogeneous transform as three.js's
    ``Matrix4.decompose`` sees it: columns normalized, and the first one negated when the
    determinant is negative (mirrored meshes, e.g. Talos's ``scale="1 -1 1"``). Keyframes
    must use the same split as the static transform or mirrored bodies turn by 180 deg."""
    R = np.array(T[:3, :3], dtype=float)
    s = np.linalg.norm(R, axis=0)
    if np.linalg.det(R) < 0:
        s[0] = -s[0]
    q = pin.Quaternion(R / s)
    q.normalize()
    return [q.x, q.y, q.z, q.w]


class MeshcatViewer:
    """Show a robot in Meshcat: configurations, trajectories, targets, frames, the CoM.

    Args:
        robot: an occtrl robot (``robot.model``, ``robot.visual_model``, ``robot.collision_model``).
        zmq_url: a running Meshcat server's zmq address (``"tcp://127.0.0.1:6000"``); None
            starts a private headless server on 127.0.0.1.
        open: open the viewer page in the system browser.
        collisions: also load the collision geometry (hidden; it doubles the HTML size).

    Example::

        with MeshcatViewer(robot) as viewer:
            viewer.play(qs, dt=0.01)
            viewer.save_html("motion.html", qs, dt=0.01)
    """

    def __init__(self, robot: Any, zmq_url: str | None = None, open: bool = False, collisions: bool = False) -> None:
        import meshcat
        from pinocchio.visualize import MeshcatVisualizer

        self.robot = robot
        self._closed = True
        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL on start
            self._vis = meshcat.Visualizer(zmq_url=zmq_url)
        self._closed = False
        self._owns_server = zmq_url is None
        self._viz = MeshcatVisualizer(
            robot.model, robot.collision_model if collisions else None, robot.visual_model
        )
        self._viz.initViewer(viewer=self._vis, open=open)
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
        """Address of the live viewer page (http on 127.0.0.1)."""
        return self._vis.url()

    @property
    def visualizer(self) -> Any:
        """The underlying ``meshcat.Visualizer`` (to draw anything else)."""
        return self._vis

    def close(self) -> None:
        """Close the connection and end the server this viewer started. Idempotent."""
        if self._closed:
            return
        self._closed = True
        window = self._vis.window
        with contextlib.suppress(Exception):
            window.zmq_socket.close(linger=0)
        proc = getattr(window, "server_proc", None)
        if self._owns_server and proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        if proc is not None:
            for stream in (proc.stdout, proc.stderr):
                with contextlib.suppress(Exception):
                    stream.close()

    def __enter__(self) -> MeshcatViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        with contextlib.suppress(Exception):
            self.close()

    def _check_open(self) -> None:
        if self._closed:
            raise OcctrlError("MeshcatViewer is closed")

    def __repr__(self) -> str:
        state = "closed" if self._closed else self.url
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
    def _body_transforms(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """Viewer node -> world transform (mesh scale included) of every visual at ``q``."""
        viz = self._viz
        if self._skeleton:
            return self._skeleton_transforms(q)
        from pinocchio.visualize.meshcat_visualizer import applyScalingOnHomegeneousTransform

        pin.forwardKinematics(viz.model, viz.data, q)
        pin.updateGeometryPlacements(viz.model, viz.data, viz.visual_model, viz.visual_data)
        out = {}
        for i, obj in enumerate(viz.visual_model.geometryObjects):
            T = applyScalingOnHomegeneousTransform(viz.visual_data.oMg[i].homogeneous, obj.meshScale)
            out[viz.getViewerNodeName(obj, pin.GeometryType.VISUAL)] = T
        return out

    def animation(self, qs: Any, dt: float, com: bool = False, targets: dict[str, Any] | None = None) -> Any:
        """A ``meshcat.animation.Animation`` of a trajectory (keyframes every ``dt``).

        Args:
            qs: configurations, shape (T, nq).
            dt: time step in seconds.
            com: also animate the CoM marker (drawn if absent).
            targets: ``{name: positions (T, 3)}`` moving target markers (drawn if absent).
        """
        from meshcat.animation import Animation

        qs = self._trajectory(qs)
        dt = self._dt(dt)
        T = qs.shape[0]
        tracks: dict[str, np.ndarray] = {}
        for name, pos in (targets or {}).items():
            pos = as_array(pos, f"targets[{name!r}]", ndim=2)
            if pos.shape != (T, 3):
                raise InputError(f"targets[{name!r}]: expected shape ({T}, 3), got {pos.shape}")
            check_finite(pos, f"targets[{name!r}]")
            tracks[self._node("targets", name)] = pos
        if com:
            tracks["markers/com"] = np.stack([self.robot.com(q) for q in qs])
            self.draw_com(tracks["markers/com"][0])
        for node, pos in tracks.items():
            if node.startswith("markers/targets/"):
                self.draw_target(node.rsplit("/", 1)[1], pos[0])

        anim = Animation(default_framerate=1.0 / dt)
        for t, q in enumerate(qs):
            with anim.at_frame(self._vis, t) as frame:
                for node, M in self._body_transforms(q).items():
                    clip = frame[node]
                    clip.set_property("position", "vector3", [float(v) for v in M[:3, 3]])
                    clip.set_property("quaternion", "quaternion", _quaternion_xyzw(M))
                for node, pos in tracks.items():
                    frame[node].set_property("position", "vector3", [float(v) for v in pos[t]])
        return anim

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
            targets: ``{name: positions (T, 3)}`` moving target markers.

        Returns:
            the path written.

        Raises:
            OcctrlError: if the page would reference an external URL.
        """
        self._check_open()
        path = Path(path)
        if qs is not None:
            qs = self._trajectory(qs)
            anim = self.animation(qs, dt, com=com, targets=targets)
            self.display(qs[0])  # static transforms carry the mesh scales the keyframes keep
            self._vis.set_animation(anim, play=True, repetitions=(2**31 - 1) if loop else 1)
        html = self._vis.static_html()
        bad = external_urls(html)
        if bad:
            raise OcctrlError(f"save_html: the page would load external resources: {bad[:3]}")
        path.write_text(html, encoding="utf-8")
        return path


__all__ = ["MeshcatViewer", "external_urls"]
