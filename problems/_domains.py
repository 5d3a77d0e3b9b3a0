"""Option domains shared by the problems (see :mod:`occtrl.options`)."""

from __future__ import annotations

from occtrl.data import lasa_names
from occtrl.options import Choices, Range

#: A LASA shape (30 names, matched case-insensitively).
SHAPE = Choices(lasa_names, what="LASA shape")
#: Comma-separated LASA shapes.
SHAPES = Choices(lasa_names, what="LASA shape", multiple=True)
#: How many of a LASA shape's 7 demonstrations are used.
N_LASA_DEMOS = Range(1, 7)
#: A seed of numpy's random generator.
SEED = Range(0, 2**32 - 1)
#: A positive weight or scale.
POSITIVE = Range(0, None, open_lo=True)
