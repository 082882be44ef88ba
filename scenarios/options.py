"""Planner options declared once, as a dataclass, and checked against that declaration.

A planner's options are the fields of one dataclass.  Each field's annotation gives its type
(``float``, ``int``, ``bool``, ``str``, ``X | None``, ``tuple[float, ...]`` or a nested options
dataclass, which also accepts a dict of its fields); :func:`option` adds what a type cannot say
(a range, a set of choices); the class docstring documents each field as ``name: meaning``.
:func:`build_options` turns keyword options (e.g. parsed from ``-o key=value``) into the
dataclass, or raises :class:`OptionError` with one line naming the option and what it expects;
:func:`describe_options` lists them for ``wsplan plan --help-options``.

Standard library only: the command line checks options before anything heavy is imported.
"""

from __future__ import annotations

import dataclasses
import json
import math
import numbers
import re
import types
import typing
from dataclasses import dataclass, fields, is_dataclass
from typing import Any, Iterator


class OptionError(TypeError, ValueError):
    """A planner was given an option it does not know, or a bad value (bad input, exit 2)."""


@dataclass(frozen=True)
class Range:
    """Allowed interval of a number (or of each number of a sequence); ``None`` = unbounded."""

    low: float | None = None
    high: float | None = None
    low_open: bool = False  # True: ``low`` itself is excluded
    high_open: bool = False

    def __contains__(self, x: float) -> bool:
        if self.low is not None and (x < self.low or (self.low_open and x == self.low)):
            return False
        return self.high is None or (x < self.high or (not self.high_open and x == self.high))

    def __str__(self) -> str:
        if self.low is not None and self.high is not None:
            return f"in {'(' if self.low_open else '['}{self.low:g}, {self.high:g}{')' if self.high_open else ']'}"
        if self.low is not None:
            return f"{'>' if self.low_open else '>='} {self.low:g}"
        if self.high is not None:
            return f"{'<' if self.high_open else '<='} {self.high:g}"
        return "any value"


POSITIVE = Range(0.0, low_open=True)
AT_LEAST_ONE = Range(1)
UNIT_INTERVAL = Range(0.0, 1.0)


def option(default: Any = dataclasses.MISSING, *, bounds: Range | None = None, choices: tuple | None = None,
           default_factory: Any = dataclasses.MISSING) -> Any:
    """A dataclass field with a declared range (``bounds``) or set of ``choices``.

    Examples
    --------
    >>> from dataclasses import fields, make_dataclass
    >>> Search = make_dataclass("Search", [("mode", str, option("greedy", choices=("greedy", "exhaustive"))),
    ...                                    ("rate", float, option(10.0, bounds=POSITIVE))])
    >>> [dict(f.metadata) for f in fields(Search)]
    [{'choices': ('greedy', 'exhaustive')}, {'bounds': Range(low=0.0, high=None, low_open=True, high_open=False)}]
    """
    meta = {k: v for k, v in (("bounds", bounds), ("choices", choices)) if v is not None}
    return dataclasses.field(default=default, default_factory=default_factory, metadata=meta)


def parse_value(text: str) -> Any:
    """A command-line option value: JSON when it parses (``4000``, ``false``, ``[1, 2]``), else the string.

    Examples
    --------
    >>> parse_value("4000"), parse_value("false"), parse_value("[1, 2]"), parse_value("leading")
    (4000, False, [1, 2], 'leading')
    """
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def parse_settings(items: list[str], context: str) -> dict[str, Any]:
    """``key=value`` strings -> options, values by :func:`parse_value`; a dotted key sets one
    field of a nested options dataclass, as ``--help-options`` names it.  :class:`OptionError`
    (naming ``context``) for an item that is not ``key=value`` with names for keys.

    Examples
    --------
    >>> parse_settings(["max_samples=4000", "trail.radii=[2, 1]", "trail.realize=2"], "--option")
    {'max_samples': 4000, 'trail': {'radii': [2, 1], 'realize': 2}}
    >>> parse_settings(["trail=1", "trail.radii=[2]"], "--option")
    Traceback (most recent call last):
    ...
    scenarios.options.OptionError: --option: trail is set both whole and by field
    """
    options: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        *outer, leaf = key.split(".")
        if not sep or not all(part.isidentifier() for part in key.split(".")):
            raise OptionError(f"{context}: {item!r}: expected KEY=VALUE, KEY a name or dotted names (trail.radii)")
        nested = options
        for part in outer:
            nested = nested.setdefault(part, {})
            if not isinstance(nested, dict):
                raise OptionError(f"{context}: {part} is set both whole and by field")
        if isinstance(nested.get(leaf), dict):
            raise OptionError(f"{context}: {leaf} is set both whole and by field")
        nested[leaf] = parse_value(value)
    return options


# ----------------------------------------------------------------------------- checking


def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _split_optional(tp: Any) -> tuple[Any, bool]:
    """``X | None`` -> (X, True); anything else -> (tp, False)."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) < len(typing.get_args(tp)):
            return (args[0] if len(args) == 1 else typing.Union[tuple(args)]), True
    return tp, False


def _is_int(v: Any) -> bool:
    return isinstance(v, numbers.Integral) and not isinstance(v, bool)  # numpy integers too, not True/False


def _is_number(v: Any) -> bool:
    """A finite real (``-o range=Infinity`` parses as JSON to inf: no option means anything by it)."""
    return isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v)


def _expected(tp: Any, meta: dict[str, Any]) -> str:
    """What an option of type ``tp`` expects, in words (``a number > 0, or null``)."""
    tp, optional = _split_optional(tp)
    bounds, choices = meta.get("bounds"), meta.get("choices")
    if choices is not None:
        text = "one of " + ", ".join(map(str, choices))
    elif tp is bool:
        text = "true or false"
    elif tp is int:
        text = "an integer" + (f" {bounds}" if bounds else "")
    elif tp is float:
        text = "a number" + (f" {bounds}" if bounds else "")
    elif tp is str:
        text = "a string"
    elif typing.get_origin(tp) in (tuple, list):
        item = (typing.get_args(tp) or (Any,))[0]
        noun = "integers" if item is int else "numbers" if item is float else "values"
        text = f"a list of {noun}" + (f" each {bounds}" if bounds else "")
    elif is_dataclass(tp):
        text = f"an object of {tp.__name__} fields"
    else:
        text = f"a {getattr(tp, '__name__', tp)}"
    return text + (", or null" if optional else "")


def _check_value(name: str, value: Any, tp: Any, meta: dict[str, Any], what: str) -> Any:
    """``value`` converted to the field's type (list -> tuple, dict -> dataclass), or OptionError."""
    base, optional = _split_optional(tp)
    if value is None and optional:
        return None
    bounds, choices = meta.get("bounds"), meta.get("choices")

    def bad() -> OptionError:
        return OptionError(f"{what} option {name}: expected {_expected(tp, meta)}, got {value!r}")

    if is_dataclass(base):
        if isinstance(value, base):
            return value
        if not isinstance(value, dict):
            raise bad()
        return build_options(base, value, what, prefix=f"{name}.")
    if choices is not None:
        if value not in choices or isinstance(value, bool) != isinstance(choices[0], bool):
            raise bad()
        return value
    if base is bool:
        ok = isinstance(value, bool)
    elif base is int:
        ok = _is_int(value) and (bounds is None or value in bounds)
    elif base is float:
        ok = _is_number(value) and (bounds is None or value in bounds)
    elif base is str:
        ok = isinstance(value, str)
    elif typing.get_origin(base) in (tuple, list):
        item = (typing.get_args(base) or (Any,))[0]
        check = _is_int if item is int else _is_number if item is float else (lambda v: True)
        ok = isinstance(value, (list, tuple)) and all(check(v) and (bounds is None or v in bounds) for v in value)
        if ok:
            value = typing.get_origin(base)(value)
    else:  # a type the checker does not know: the planner's own code decides
        ok = True
    if not ok:
        raise bad()
    return value


def build_options(cls: type, options: dict[str, Any], what: str = "planner", prefix: str = "") -> Any:
    """``cls(**options)`` after checking every option's name, type and range against ``cls``.

    Parameters
    ----------
    cls : an options dataclass (see the module docstring).
    options : option name -> value, as parsed from JSON (lists for tuples, dicts for nested options).
    what : whose options these are, for the messages (``"rrt option range: expected ..."``).
    prefix : name of the enclosing option, for nested dataclasses (``"fns."``).

    Raises
    ------
    OptionError
        One line naming the option and what it expects.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> @dataclass
    ... class Options:
    ...     "rate: samples per second; mode: how."
    ...     rate: float = option(10.0, bounds=POSITIVE)
    ...     mode: str = option("fast", choices=("fast", "exact"))
    >>> build_options(Options, {"rate": 2})
    Options(rate=2, mode='fast')
    >>> build_options(Options, {"rate": -1}, "demo")
    Traceback (most recent call last):
    ...
    scenarios.options.OptionError: demo option rate: expected a number > 0, got -1
    >>> build_options(Options, {"speed": 1}, "demo")
    Traceback (most recent call last):
    ...
    scenarios.options.OptionError: unknown demo option speed; known: rate, mode
    """
    known = {f.name: f for f in fields(cls) if f.init}
    unknown = [k for k in options if k not in known]
    if unknown:
        raise OptionError(f"unknown {what} option {prefix}{unknown[0]}; known: {', '.join(prefix + k for k in known)}")
    hints = _hints(cls)
    values = {k: _check_value(prefix + k, v, hints[k], dict(known[k].metadata), what) for k, v in options.items()}
    try:
        return cls(**values)
    except (TypeError, ValueError) as exc:  # a dataclass's own __post_init__ check
        raise OptionError(f"{what} options: {exc}") from None


# ----------------------------------------------------------------------------- documentation

_DOC_ENTRY = r"(?:^|(?<=;)|(?<=\n))\s*((?:\w+)(?:,\s*\w+)*):\s"


def option_docs(cls: type) -> dict[str, str]:
    """Each field's meaning from the ``name: meaning`` entries of the class docstrings (bases too).

    An entry may name several fields (``a, b: meaning``) and several entries may share a line
    separated by ``;`` (``max_depth: ...; max_subdivisions: ...``).

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> @dataclass
    ... class Options:
    ...     "rate, burst: samples per second; mode: how."
    ...     rate: float = 1.0
    ...     burst: float = 2.0
    ...     mode: str = "fast"
    >>> option_docs(Options)
    {'rate': 'samples per second', 'burst': 'samples per second', 'mode': 'how.'}
    """
    names = {f.name for f in fields(cls)}
    docs: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        text = klass.__dict__.get("__doc__") or ""
        marks = [m for m in re.finditer(_DOC_ENTRY, text) if {n.strip() for n in m.group(1).split(",")} <= names]
        for m, nxt in zip(marks, marks[1:] + [None]):
            meaning = " ".join(text[m.end(): nxt.start() if nxt else len(text)].split()).rstrip(";")
            for n in m.group(1).split(","):
                docs[n.strip()] = meaning
    return docs


def _default(f: dataclasses.Field) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return dataclasses.MISSING


def iter_options(cls: type, prefix: str = "") -> Iterator[tuple[str, Any, str, str]]:
    """``(name, default, expects, meaning)`` of every option, nested options as ``outer.inner``.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> @dataclass
    ... class Options:
    ...     "rate: per second; depth: how deep."
    ...     rate: float | None = None
    ...     depth: int = option(3, bounds=AT_LEAST_ONE)
    >>> list(iter_options(Options))
    [('rate', None, 'a number, or null', 'per second'), ('depth', 3, 'an integer >= 1', 'how deep.')]
    """
    hints, docs = _hints(cls), option_docs(cls)
    for f in fields(cls):
        if not f.init:
            continue
        base, _ = _split_optional(hints[f.name])
        if is_dataclass(base):
            yield from iter_options(base, prefix=f"{prefix}{f.name}.")
        else:
            yield prefix + f.name, _default(f), _expected(hints[f.name], dict(f.metadata)), docs.get(f.name, "")


def describe_options(cls: type) -> str:
    """The options of ``cls`` as text: ``name = default`` (what it expects), then its meaning.

    Examples
    --------
    >>> from dataclasses import make_dataclass
    >>> Sampler = make_dataclass("Sampler", [("samples", int, option(100, bounds=AT_LEAST_ONE))])
    >>> Sampler.__doc__ = "samples: states drawn per batch."
    >>> print(describe_options(Sampler))
      samples = 100  (an integer >= 1)
          states drawn per batch.
    """
    lines = []
    for name, default, expects, meaning in iter_options(cls):
        try:
            shown = json.dumps(default)
        except TypeError:
            shown = repr(default)
        lines.append(f"  {name} = {shown}  ({expects})")
        if meaning:
            lines.append(f"      {meaning}")
    return "\n".join(lines)
