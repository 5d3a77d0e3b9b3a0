"""Models fitted on demonstrations; each emits a :class:`~occtrl.reference.Reference`."""

from ..reference import Reference

__all__ = ["Reference"]
