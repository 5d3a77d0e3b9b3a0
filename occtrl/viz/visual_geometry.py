"""A robot's visual geometry as a viewer needs it: every mesh referenced by its file, none
loaded.

:func:`pinocchio.buildGeomFromUrdf` reads every visual mesh into a collision structure
(Talos: 0.9 s, G1: 2.1 s here) that a viewer never uses: Meshcat reads the mesh files
itself. :func:`visual_model` lets Pinocchio parse the URDF's visuals (names, frames,
placements, scales, colours, primitives) with each mesh file swapped for a one-triangle
placeholder, then puts the real file paths back (Talos: 10 ms). The result equals
``robot.visual_model`` in everything but the loaded triangles (tested on Talos and iCub).
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
from pathlib import Path

import pinocchio as pin

from ..exceptions import DataFileError
from ..robots.robot import Robot

_MESH = re.compile(r"(<mesh\b[^>]*?\bfilename\s*=\s*)([\"'])(.*?)\2", re.S)
_PLACEHOLDER = "solid p\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid p\n"


def resolve_uri(uri: str, urdf: Path, package_dirs: list[str]) -> str:
    """Absolute path of a URDF resource: ``package://pkg/rest`` searched in ``package_dirs``
    then ``$ROS_PACKAGE_PATH`` (as Pinocchio does), ``file://path``, or a path relative to
    the URDF's folder.

    Raises:
        DataFileError: a package resource found in none of the folders.
    """
    if uri.startswith("package://"):
        rest = uri[len("package://") :]
        dirs = [*package_dirs, *os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep)]
        for d in filter(None, dirs):
            candidate = Path(d) / rest
            if candidate.is_file():
                return str(candidate)
        raise DataFileError(f"{urdf}: mesh {uri} not found in the package folders {dirs}")
    if uri.startswith("file://"):
        return uri[len("file://") :]
    path = Path(uri)
    return str(path if path.is_absolute() else urdf.parent / path)


def visual_model(robot: Robot) -> pin.GeometryModel:
    """The visual geometry of ``robot`` (an occtrl Robot with ``urdf`` and ``package_dirs``)
    with mesh paths, not meshes; an empty model for a robot without a URDF."""
    if getattr(robot, "urdf", None) is None:
        return pin.GeometryModel()
    urdf = Path(robot.urdf)
    files: list[str] = []
    tmp = Path(tempfile.mkdtemp(prefix="occtrl-visuals-"))  # private (0700), removed below
    try:
        def swap(m: re.Match[str]) -> str:
            files.append(m.group(3))
            placeholder = tmp / f"{len(files) - 1}.stl"
            placeholder.write_text(_PLACEHOLDER)
            return f"{m.group(1)}{m.group(2)}{placeholder}{m.group(2)}"

        text = _MESH.sub(swap, urdf.read_text(encoding="utf-8"))
        model = pin.buildGeomFromUrdfString(robot.model, text, pin.GeometryType.VISUAL, package_dirs=list(robot.package_dirs))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    for geom in model.geometryObjects:
        path = Path(geom.meshPath)
        if path.parent == tmp and path.stem.isdigit():
            geom.meshPath = resolve_uri(files[int(path.stem)], urdf, list(robot.package_dirs))
    return model


__all__ = ["resolve_uri", "visual_model"]
