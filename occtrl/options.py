"""Options of a problem, read from the signature of its ``run()``.

A problem declares each option once, as a keyword parameter of ``run(out_dir, ...)``: the
annotation gives the type (``int``, ``float``, ``str`` or ``bool``) and, through
``typing.Annotated``, its domain (:class:`Range` or :class:`Choices`); the default is the
parameter's default; the one-line help is the parameter's entry in the ``Args:`` section of
the docstring (Google style)::

    def run(
        out_dir: Path,
        n_demos: Annotated[int, Range(1, 7)] = 5,
        shape: Annotated[str, Choices(lasa_names, what="LASA shape")] = "Snake",
    ) -> dict[str, Any]:
        \"\"\"...

        Args:
            n_demos: number of demonstrations used.
            shape: LASA shape.
        \"\"\"

:func:`options_of` turns that into :class:`Option` objects, which parse command-line text
(``-o n_demos=3``), check values (also those given from Python) and describe themselves for
``occtrl run NAME --help``. A value outside its domain raises :class:`InputError` naming
the option: a one-line error, never a silent clamp.
"""

from __future__ import annotations

import inspect
import math
import re
import typing
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from .exceptions import InputError, UnknownNameError

_TYPES = (bool, int, float, str)
_INT_TEXT = re.compile(r"[+-]?\d+")
_TRUE, _FALSE = ("1", "true", "yes", "on"), ("0", "false", "no", "off")


@dataclass(frozen=True)
class Range:
    """Interval of a numeric option: ``lo <= value <= hi`` (None: unbounded on that side;
    ``open_lo``: ``lo < value``, e.g. a positive weight). Floats must also be finite."""

    lo: float | None = None
    hi: float | None = None
    open_lo: bool = False

    def check(self, value: float) -> None:
        if isinstance(value, float) and not math.isfinite(value):
            raise ValueError(f"{value} is not a finite number")
        below = self.lo is not None and (value <= self.lo if self.open_lo else value < self.lo)
        if below or (self.hi is not None and value > self.hi):
            raise ValueError(f"{value!r} is outside {self.describe()}")

    def describe(self) -> str:
        lo = "-inf" if self.lo is None else f"{self.lo:g}"
        hi = "inf" if self.hi is None else f"{self.hi:g}"
        return f"{'(' if self.open_lo or self.lo is None else '['}{lo}, {hi}{')' if self.hi is None else ']'}"


@dataclass(frozen=True)
class Choices:
    """A string option taking one of ``values`` (or, with ``multiple``, a comma-separated
    list of them, empty if ``allow_empty``). ``values`` may be a callable returning them
    (evaluated when checked, so that declaring the option costs nothing); ``what`` names a
    value in messages; ``extra`` are accepted words that stand for something else (``"all"``).
    Names match case-insensitively, as the loaders do."""

    values: Iterable[str] | Callable[[], Iterable[str]]
    what: str = "value"
    multiple: bool = False
    extra: tuple[str, ...] = ()
    allow_empty: bool = False

    def names(self) -> list[str]:
        vals = self.values() if callable(self.values) else self.values
        return [*self.extra, *vals]

    def check(self, value: str) -> None:
        if value in self.extra or (self.multiple and self.allow_empty and value == ""):
            return
        items = value.split(",") if self.multiple else [value]
        if any(not v for v in items):
            raise ValueError(f"expected {'a comma-separated list of ' if self.multiple else 'a '}{self.what} name, got {value!r}")
        names = [n for n in self.names() if n not in self.extra or not self.multiple]
        lower = {n.lower() for n in names}
        for v in items:
            if v.lower() not in lower:
                raise UnknownNameError(self.what, v, names)

    def describe(self) -> str:
        names = self.names()
        shown = ", ".join(names[:8]) + (", ..." if len(names) > 8 else "")
        return ("comma-separated, of " if self.multiple else "one of ") + shown


@dataclass(frozen=True)
class Option:
    """One keyword option of a problem's ``run()``."""

    name: str
    type: type
    default: Any
    help: str = ""
    domain: Range | Choices | None = None

    def parse(self, text: str) -> Any:
        """Convert command-line text to a checked value."""
        raw = text.strip()
        if self.type is bool:
            if raw.lower() not in _TRUE + _FALSE:
                raise InputError(f"option {self.name}: {text!r} is not a valid bool (true/false, yes/no, 1/0)")
            return raw.lower() in _TRUE
        if self.type is int and not _INT_TEXT.fullmatch(raw):
            raise InputError(f"option {self.name}: {text!r} is not a valid int")
        try:
            value = self.type(raw)
        except ValueError:
            raise InputError(f"option {self.name}: {text!r} is not a valid {self.type.__name__}") from None
        return self.check(value)

    def check(self, value: Any) -> Any:
        """Check a value given from Python (or parsed); returns it converted to the type
        (an int where a float is expected). Raises InputError naming the option."""
        ok = isinstance(value, self.type) and not (self.type is int and isinstance(value, bool))
        if self.type is float and isinstance(value, int) and not isinstance(value, bool):
            value, ok = float(value), True
        if not ok:
            raise InputError(f"option {self.name}: expected {self.type.__name__}, got {type(value).__name__} {value!r}")
        if self.domain is not None:
            try:
                self.domain.check(value)
            except UnknownNameError as exc:
                raise InputError(f"option {self.name}: {exc}") from None
            except ValueError as exc:
                raise InputError(f"option {self.name}: {exc}") from None
        return value

    def describe(self) -> str:
        """``"n_demos (int in [1, 7], default 5): number of demonstrations"``."""
        kind = self.type.__name__
        if self.domain is not None:
            kind += (" in " if isinstance(self.domain, Range) else ", ") + self.domain.describe()
        return f"{self.name} ({kind}; default {self.default!r}): {self.help}".rstrip(": ")


def _arg_help(doc: str | None) -> dict[str, str]:
    """``{name: first line}`` of the ``Args:`` section of a Google-style docstring."""
    out: dict[str, str] = {}
    lines = inspect.cleandoc(doc or "").splitlines()
    try:
        start = next(i for i, line in enumerate(lines) if line.strip() == "Args:")
    except StopIteration:
        return out
    indent = None
    for line in lines[start + 1 :]:
        if not line.strip():
            continue
        depth = len(line) - len(line.lstrip())
        if depth == 0:
            break
        indent = depth if indent is None else indent
        m = re.match(r"(\w+)(?:\s*\([^)]*\))?:\s*(.*)", line.strip())
        if depth == indent and m:
            out[m.group(1)] = m.group(2)
    return out


def options_of(run: Callable[..., Any]) -> dict[str, Option]:
    """The options of a problem's ``run(out_dir, **options)``, in signature order.

    Raises:
        InputError: for a parameter without a default or of a type the command line cannot
            give (the problem is malformed).
    """
    hints = typing.get_type_hints(run, include_extras=True)
    helps = _arg_help(run.__doc__)
    params = list(inspect.signature(run).parameters.values())[1:]  # after out_dir
    out: dict[str, Option] = {}
    for p in params:
        if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            continue
        hint = hints.get(p.name, str)
        domain = None
        if typing.get_origin(hint) is typing.Annotated:
            base, *meta = typing.get_args(hint)
            domain = next((m for m in meta if isinstance(m, (Range, Choices))), None)
        else:
            base = hint
        if base not in _TYPES or p.default is inspect.Parameter.empty:
            raise InputError(f"{run.__module__}.run: option {p.name!r} needs a default and a type among bool, int, float, str")
        out[p.name] = Option(p.name, base, p.default, helps.get(p.name, ""), domain)
    return out


def parse_options(pairs: Iterable[str], options: Mapping[str, Option]) -> dict[str, Any]:
    """``["key=value", ...]`` (command line) to checked values; ``-`` in a key reads ``_``."""
    out: dict[str, Any] = {}
    for pair in pairs:
        if "=" not in pair:
            raise InputError(f"option {pair!r} is not of the form key=value")
        key, raw = pair.split("=", 1)
        key = key.strip().replace("-", "_")
        if key not in options:
            raise InputError(f"unknown option {key!r}; known: {', '.join(options) or 'none'}")
        out[key] = options[key].parse(raw)
    return out


def check_options(values: Mapping[str, Any], options: Mapping[str, Option]) -> dict[str, Any]:
    """Check keyword values given from Python against the declared options."""
    unknown = [k for k in values if k not in options]
    if unknown:
        raise InputError(f"unknown option {unknown[0]!r}; known: {', '.join(options) or 'none'}")
    return {k: options[k].check(v) for k, v in values.items()}


__all__ = ["Choices", "Option", "Range", "check_options", "options_of", "parse_options"]
