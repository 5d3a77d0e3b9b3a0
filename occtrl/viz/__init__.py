"""Viewers: matplotlib figures like the chapter's, and Meshcat (live and as HTML)."""

from __future__ import annotations

from typing import Any

_PLOTS = (
    "plot_activation",
    "plot_band",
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


def __getattr__(name: str) -> Any:  # meshcat (zmq, tornado, IPython) loads only when asked
    if name in ("MeshcatViewer", "external_urls"):
        from . import meshcat_viewer

        return getattr(meshcat_viewer, name)
    if name in _PLOTS:  # matplotlib loads only when a figure is drawn
        from . import plots

        return getattr(plots, name)
    raise AttributeError(f"module 'occtrl.viz' has no attribute {name!r}")
