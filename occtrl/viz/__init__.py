"""Viewers: matplotlib figures like the chapter's, and Meshcat (live and as HTML)."""

__all__: list[str] = []
