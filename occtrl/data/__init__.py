"""Demonstrations: containers, file formats and the embedded LASA handwriting data."""

from .demo import Demo, finite_difference
from .demos import Demos
from .lasa import lasa, lasa_names, multi_model_names

__all__ = ["Demo", "Demos", "finite_difference", "lasa", "lasa_names", "multi_model_names"]
