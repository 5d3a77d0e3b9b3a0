"""Viewers: matplotlib figures like the chapter's, and Meshcat (live and as HTML)."""

from __future__ import annotations

from typing import Any

__all__: list[str] = ["MeshcatViewer", "external_urls"]


def __getattr__(name: str) -> Any:  # meshcat (zmq, tornado, IPython) loads only when asked
    if name in ("MeshcatViewer", "external_urls"):
        from . import meshcat_viewer

        return getattr(meshcat_viewer, name)
    raise AttributeError(f"module 'occtrl.viz' has no attribute {name!r}")
