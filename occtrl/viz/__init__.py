"""Viewers: matplotlib figures like the chapter's, and Meshcat (live and as HTML).

Modules: :mod:`~occtrl.viz.plots` (figures of models, references, closed loops),
:mod:`~occtrl.viz.flow` (flow fields of dynamical systems), :mod:`~occtrl.viz.meshcat_viewer`
(:class:`MeshcatViewer`) on a :mod:`~occtrl.viz.meshcat_server` or a
:mod:`~occtrl.viz.scene_recorder`, :mod:`~occtrl.viz.keyframes` and
:mod:`~occtrl.viz.visual_geometry` (what the HTML animations are made of). Everything loads
on first use: importing occtrl imports neither matplotlib nor meshcat.
"""

from __future__ import annotations

import importlib
import importlib.util
from typing import Any

_PLOTS = (
    "plot_activation",
    "plot_band",
    "plot_closed_loop",
    "plot_durations",
    "plot_gaussians",
    "plot_hsmm_lqt",
    "plot_matrix",
    "plot_stepwise_reference",
    "plot_transition_graph",
    "save_figure",
    "state_colors",
)
__all__: list[str] = ["MeshcatViewer", "external_urls", *_PLOTS]


def __getattr__(name: str) -> Any:  # meshcat (zmq, tornado, IPython) and matplotlib load only when asked
    if name in ("MeshcatViewer", "external_urls"):
        from . import meshcat_viewer

        return getattr(meshcat_viewer, name)
    if name in _PLOTS:
        from . import plots

        return getattr(plots, name)
    if not name.startswith("_") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'occtrl.viz' has no attribute {name!r}")
