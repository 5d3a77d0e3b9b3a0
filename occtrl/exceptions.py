"""Exceptions raised by occtrl.

Every error occtrl raises on purpose derives from :class:`OcctrlError`, so a caller can
catch all of them at once. Errors about what the user passed in also derive from
``ValueError`` (or ``KeyError`` / ``FileNotFoundError``), so generic code that catches
those keeps working.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class OcctrlError(Exception):
    """Root of every exception raised by occtrl."""


class InputError(OcctrlError, ValueError):
    """The caller passed data of the wrong shape, type or content."""


class UnknownNameError(OcctrlError, KeyError):
    """A name (problem, robot, LASA shape, frame) is not known.

    The message lists the nearest valid names.
    """

    def __init__(self, kind: str, name: str, valid: Iterable[str]) -> None:
        self.kind = kind
        self.name = name
        self.valid = sorted(valid)
        close = difflib.get_close_matches(name, self.valid, n=3, cutoff=0.4)
        if close:
            hint = "did you mean " + ", ".join(repr(c) for c in close) + "?"
        else:
            hint = "valid names: " + ", ".join(self.valid[:12]) + (" ..." if len(self.valid) > 12 else "")
        super().__init__(f"unknown {kind} {name!r}; {hint}")

    def __str__(self) -> str:  # KeyError quotes its message otherwise
        return str(self.args[0])


class OutOfRangeError(OcctrlError, IndexError):
    """An index (a step of a horizon, a sample) is outside what it indexes, or is not an index."""


class DataFileError(OcctrlError, FileNotFoundError):
    """A data file is missing, unreadable or malformed."""


class NotFittedError(OcctrlError, RuntimeError):
    """A model was used before ``fit``."""


class SolverError(OcctrlError, RuntimeError):
    """A numerical solver failed (status is in the message)."""


class ConvergenceWarning(UserWarning):
    """An iterative method stopped before meeting its tolerance."""


class DegenerateDataWarning(UserWarning):
    """The data were degenerate (repeated points, a constant dimension, ...) and a fallback was taken."""


class JointLimitWarning(UserWarning):
    """A configuration was outside the joint limits and was clamped."""


class KernelWarning(UserWarning):
    """A compiled kernel could not be built, cached or loaded; the numpy code ran instead."""
