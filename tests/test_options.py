"""Problem options read from run()'s signature: types, domains, help, parsing, checks."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import pytest

from occtrl.exceptions import InputError
from occtrl.options import Choices, Range, check_options, options_of, parse_options


def run(
    out_dir: Path,
    n: Annotated[int, Range(1, 7)] = 5,
    w: Annotated[float, Range(0.0, None, open_lo=True)] = 1e-3,
    shape: Annotated[str, Choices(lambda: ["Angle", "Snake"], what="LASA shape")] = "Snake",
    methods: Annotated[str, Choices(("a", "b"), what="method", multiple=True, extra=("all",))] = "a,b",
    figs: Annotated[str, Choices(("a", "b"), multiple=True, allow_empty=True)] = "",
    html: bool = True,
) -> dict:
    """A problem.

    Args:
        n: number of demos, with a
            continuation line.
        w (float): a positive weight.
        shape: LASA shape.
        methods: methods.
        figs: figures.
        html: write html.
    """
    return {}


OPTS = options_of(run)


def test_signature_gives_types_defaults_domains_and_help():
    assert list(OPTS) == ["n", "w", "shape", "methods", "figs", "html"]
    n = OPTS["n"]
    assert (n.type, n.default, n.domain, n.help) == (int, 5, Range(1, 7), "number of demos, with a")
    assert OPTS["w"].help == "a positive weight." and OPTS["html"].type is bool and OPTS["html"].domain is None
    assert OPTS["n"].describe() == "n (int in [1, 7]; default 5): number of demos, with a"
    assert "(0, inf)" in OPTS["w"].describe() and "one of Angle, Snake" in OPTS["shape"].describe()


@pytest.mark.parametrize(
    "pair, match",
    [
        ("n=100", "option n: 100 is outside \\[1, 7\\]"),
        ("n=-1", "outside"),
        ("n=2.5", "not a valid int"),
        ("n=three", "not a valid int"),
        ("w=0", "outside \\(0, inf\\)"),
        ("w=nan", "option w: nan is not a finite number"),
        ("w=inf", "not a finite number"),
        ("shape=Snak", "option shape: unknown LASA shape 'Snak'; did you mean 'Snake'"),
        ("methods=a,,b", "comma-separated list"),
        ("methods=a,c", "unknown method 'c'"),
        ("html=maybe", "not a valid bool"),
        ("colour=red", "unknown option 'colour'; known: n, w, shape"),
        ("n", "not of the form key=value"),
    ],
)
def test_bad_text_is_one_named_error(pair, match):
    with pytest.raises(InputError, match=match):
        parse_options([pair], OPTS)


def test_good_text():
    got = parse_options(["n=7", "w=2", "shape=snake", "methods=all", "figs=", "html=no", " n = 1 "], OPTS)
    assert got == {"n": 1, "w": 2.0, "shape": "snake", "methods": "all", "figs": "", "html": False}
    assert isinstance(got["w"], float)
    assert parse_options(["methods=b,a"], OPTS) == {"methods": "b,a"}


def test_python_values_are_checked_too():
    assert check_options({"n": 3, "w": 1}, OPTS) == {"n": 3, "w": 1.0}
    for bad, match in [({"n": 2.0}, "expected int, got float"), ({"n": True}, "expected int"), ({"n": 0}, "outside"),
                       ({"w": float("nan")}, "finite"), ({"html": 1}, "expected bool"), ({"x": 1}, "unknown option 'x'")]:
        with pytest.raises(InputError, match=match):
            check_options(bad, OPTS)


def test_malformed_run_is_reported():
    def no_default(out_dir, n: int):
        return {}

    def bad_type(out_dir, n: list = ()):
        return {}

    for f in (no_default, bad_type):
        with pytest.raises(InputError, match="option 'n' needs a default and a type"):
            options_of(f)
