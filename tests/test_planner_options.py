"""Planner declarations and the option checks built on them (scenarios.options)."""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest

from scenarios import OptionError, declaration_of, get_planner, planner_names
from scenarios.options import (
    AT_LEAST_ONE,
    POSITIVE,
    UNIT_INTERVAL,
    Range,
    build_options,
    iter_options,
    option,
    option_docs,
)


@dataclass
class Inner:
    """step: a positive step; count: how many."""

    step: float = option(0.5, bounds=POSITIVE)
    count: int = 3


@dataclass
class Outer:
    """Options of a made-up planner.

    rate: a probability.
    sizes: one positive size per link,
        several lines long.
    mode, level: two fields sharing one entry.
    inner: nested options.
    """

    rate: float | None = option(None, bounds=UNIT_INTERVAL)
    sizes: tuple[float, ...] = (1.0,)
    mode: str = option("a", choices=("a", "b"))
    level: int = option(1, bounds=AT_LEAST_ONE)
    inner: Inner = field(default_factory=Inner)


def test_good_options_are_converted_to_the_declared_types():
    opts = build_options(Outer, {"sizes": [2, 3.5], "inner": {"count": 4}, "rate": None})  # None: an optional
    assert opts.rate is None and opts.sizes == (2, 3.5) and isinstance(opts.sizes, tuple)
    assert opts.inner == Inner(0.5, 4)
    assert build_options(Outer, {"rate": 1}).rate == 1  # an integer is a number


@pytest.mark.parametrize("options, message", [
    ({"nosuch": 1}, "unknown demo option nosuch; known: rate, sizes, mode, level, inner"),
    ({"rate": 1.5}, "demo option rate: expected a number in [0, 1], or null, got 1.5"),
    ({"rate": True}, "demo option rate: expected a number in [0, 1], or null, got True"),
    ({"rate": "0.5"}, "demo option rate: expected a number in [0, 1], or null, got '0.5'"),
    ({"sizes": [1, "x"]}, "demo option sizes: expected a list of numbers, got [1, 'x']"),
    ({"sizes": 1}, "demo option sizes: expected a list of numbers, got 1"),
    ({"mode": "c"}, "demo option mode: expected one of a, b, got 'c'"),
    ({"rate": float("inf")}, "demo option rate: expected a number in [0, 1], or null, got inf"),
    ({"inner": {"step": float("inf")}}, "demo option inner.step: expected a number > 0, got inf"),
    ({"sizes": [1, float("nan")]}, "demo option sizes: expected a list of numbers, got [1, nan]"),
    ({"level": 0}, "demo option level: expected an integer >= 1, got 0"),
    ({"level": 2.0}, "demo option level: expected an integer >= 1, got 2.0"),
    ({"level": None}, "demo option level: expected an integer >= 1, got None"),
    ({"inner": {"step": 0}}, "demo option inner.step: expected a number > 0, got 0"),
    ({"inner": {"bogus": 0}}, "unknown demo option inner.bogus; known: inner.step, inner.count"),
    ({"inner": 3}, "demo option inner: expected an object of Inner fields, got 3"),
])
def test_bad_options_are_named_with_what_they_expect(options, message):
    with pytest.raises(OptionError) as err:
        build_options(Outer, options, "demo")
    assert str(err.value) == message


def test_ranges_include_or_exclude_their_ends():
    assert 0 in Range(0) and 0 not in POSITIVE and 1e-12 in POSITIVE
    assert 1 in UNIT_INTERVAL and 1 not in Range(0, 1, high_open=True) and -1 not in UNIT_INTERVAL
    assert (str(POSITIVE), str(AT_LEAST_ONE), str(UNIT_INTERVAL)) == ("> 0", ">= 1", "in [0, 1]")


def test_docstring_entries_document_each_field():
    assert option_docs(Outer) == {"rate": "a probability.", "sizes": "one positive size per link, several lines long.",
                                  "mode": "two fields sharing one entry.", "level": "two fields sharing one entry.",
                                  "inner": "nested options."}
    assert option_docs(Inner) == {"step": "a positive step", "count": "how many."}
    names = [name for name, *_ in iter_options(Outer)]
    assert names == ["rate", "sizes", "mode", "level", "inner.step", "inner.count"]


@pytest.mark.parametrize("name", ["wsplan", "wsplan_paper", "prm", "prmstar", "rrt", "rrtconnect", "rrtstar",
                                  "informedrrtstar", "bitstar", "kpiece1", "fmt", "sorrtstar", "aorrtc", "bkpiece1",
                                  "lbkpiece1", "bfmt", "rrtconnect_shortcut"])
def test_every_registered_planner_declares_documented_options(name):
    assert name in planner_names()
    planner = get_planner(name)
    declaration, fixed = declaration_of(planner)
    assert declaration is not None and declaration.name == name and declaration.function is planner and not fixed
    undocumented = [option for option, _, _, meaning in iter_options(declaration.options) if not meaning]
    assert not undocumented, f"{name}: options without a docstring entry: {undocumented}"
    assert declaration.check({}) == declaration.options()  # the defaults pass their own checks


def test_a_variant_is_checked_with_the_options_it_fixes():
    declaration, fixed = declaration_of(get_planner("prm+max_samples=4000"))
    assert declaration.name == "prm" and fixed == {"max_samples": 4000}
    with pytest.raises(OptionError, match="max_samples"):
        get_planner("prm+max_samples=0")
