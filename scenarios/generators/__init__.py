"""Seeded scenario generators: random polygon worlds, narrow passages and concave worlds.

Modules: :mod:`~scenarios.generators.common` (shared helpers and certificates),
:mod:`~scenarios.generators.polygons` (``random_polygons``), :mod:`~scenarios.generators.narrow`
(``door``, ``corridor``, ``zigzag``) and :mod:`~scenarios.generators.concave` (``bugtrap``,
``rooms``) and :mod:`~scenarios.generators.maps` (``map``: a scenario on an occupancy-grid map
file).  This package holds the registry :data:`GENERATORS` and the checked entry point
:func:`generate`; every name listed in ``__all__`` is imported from here.

Every generator is ``gen(seed, links=4, width=None, base="mobile", *, ...) -> Scenario`` and is
byte-for-byte reproducible: all randomness comes from ``numpy.random.default_rng(seed)``, every
coordinate and angle is rounded to :data:`DECIMALS` decimals *before* it is checked, and the
result is passed through :func:`scenarios.model.from_json`, so what a generator returns is
exactly what its file loads as.  ``provenance`` is ``{"generator", "seed", "params"}`` with
every argument but the seed, so ``GENERATORS[g](seed=s, **params)`` regenerates the scenario.

Robots follow the paper: ``links`` equal links (1 to 20) of length ``link_length`` and one
``width`` (1 link = rigid rod, 4 = 4R, 6 = 6R); the width defaults to the paper's 0.2, or to
the same proportion of shorter links (:func:`default_width`).  ``base="fixed"`` pins key point 0
at the start base.  Every generator also takes ``name`` (default
``<generator>_<chain>_s<seed>``, e.g. ``door_4r_s3``) and ``tags`` (added to its own).

Narrow passages (``door``, ``corridor``, ``zigzag``, ``bugtrap``, ``rooms``) have a free gap of ``gap`` (default
2.2 widths; accepted range ``width < gap <= 2.5 * width``).  Solvability is not left to
chance: each narrow generator builds a *certificate* motion through the narrow part -- the
chain following its leading key point along the passage's centre line ("follow the leader"),
or for a fixed base the last link sliding out of the passage while the rest of the arm keeps
its end on the passage axis -- and checks it densely with the judge's :class:`World`.  Only
the reconfiguration in the open rooms at either end is not certified (the rooms are sized to
several chain lengths so that it is easy); ``bugtrap`` certifies the whole motion from start to
goal.  ``random_polygons`` checks that the conservative disc free space connects every start
key point to its goal key point.
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from ..model import Scenario
from .common import DECIMALS, NARROW_MAX_WIDTHS, GeneratorError, default_width, follow_the_leader
from .concave import bugtrap, rooms
from .maps import occupancy_map
from .narrow import corridor, door, zigzag
from .polygons import random_polygons

GENERATORS: dict[str, Callable[..., Scenario]] = {
    "random_polygons": random_polygons,
    "door": door,
    "corridor": corridor,
    "zigzag": zigzag,
    "bugtrap": bugtrap,
    "rooms": rooms,
    "map": occupancy_map,
}
"""Generator registry: ``GENERATORS[kind](seed, links=4, width=0.2, base="mobile", **params)``.
Each function's docstring documents its parameters; :func:`generate` is the checked entry point."""


def generate(kind: str, seed: int, **params: Any) -> Scenario:
    """Run the registered generator ``kind`` with a seed and its parameters.

    Parameters
    ----------
    kind : str
        A key of :data:`GENERATORS`.
    seed : int
        The generator's seed.
    **params
        The generator's keyword parameters.

    Returns
    -------
    Scenario

    Raises
    ------
    GeneratorError
        For an unknown kind or parameter, a badly typed value, or parameters that describe no
        valid scenario.

    Examples
    --------
    >>> generate("door", 3, links=2).name
    'door_2r_s3'
    >>> generate("door", 3, colour="red")
    Traceback (most recent call last):
    ...
    scenarios.generators.common.GeneratorError: door has no parameter colour; accepted: ...
    """
    check_params(kind, params)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise GeneratorError(f"{kind}: the seed must be an integer >= 0, got {seed!r}")
    try:
        return GENERATORS[kind](seed, **params)
    except (TypeError, ValueError) as exc:  # a value of the right type that still describes nothing
        raise GeneratorError(f"{kind}: bad parameter value ({exc})") from None


def check_params(kind: str, params: dict) -> None:
    """:class:`GeneratorError` unless generator ``kind`` exists and takes each of ``params`` with a
    value of its declared type (``float | None``, ``tuple[float, float]``, ...; the seed is not a
    parameter).

    Examples
    --------
    >>> check_params("door", {"gap": 0.5, "links": 3})
    >>> check_params("door", {"gap": "abc"})
    Traceback (most recent call last):
    ...
    scenarios.generators.common.GeneratorError: door: parameter gap: expected float | None, got 'abc'
    """
    import inspect

    if kind not in GENERATORS:
        raise GeneratorError(f"unknown generator {kind!r}; known: {', '.join(GENERATORS)}")
    signature = inspect.signature(GENERATORS[kind]).parameters
    accepted = [p for p in signature if p != "seed"]
    unknown = sorted(set(params) - set(accepted))
    if unknown:
        raise GeneratorError(f"{kind} has no parameter {', '.join(unknown)}; accepted: {', '.join(accepted)}")
    for key, value in params.items():
        annotation = signature[key].annotation
        if isinstance(annotation, str) and not _fits(annotation, value):
            raise GeneratorError(f"{kind}: parameter {key}: expected {annotation}, got {value!r}")


def _fits(annotation: str, value) -> bool:
    """Whether ``value`` (as JSON gives it) is of the annotated type (``int``, ``float``, ``bool``,
    ``str``, ``None``, ``tuple[...]`` / ``list[...]`` of numbers or strings, or a union of those)."""
    def number(v):
        return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) and math.isfinite(v)

    for kind in (a.strip() for a in annotation.split("|")):
        if (kind == "None" and value is None or kind == "bool" and isinstance(value, bool)
                or kind == "int" and number(value) and float(value).is_integer()
                or kind == "float" and number(value) or kind == "str" and isinstance(value, str)):
            return True
        if kind.startswith(("tuple[", "list[")) and isinstance(value, (list, tuple)):
            item = kind[kind.index("[") + 1:].split(",")[0].strip(" ]")
            if all(number(v) if item in ("float", "int") else isinstance(v, str) for v in value):
                return True
    return False


def regenerate(scenario: Scenario) -> Scenario:
    """Rebuild a generated scenario from its provenance (byte-identical when nothing was edited).

    Parameters
    ----------
    scenario : Scenario
        A scenario whose ``provenance`` names its generator, seed and parameters.

    Returns
    -------
    Scenario

    Examples
    --------
    >>> s = generate("zigzag", 5, links=2)
    >>> regenerate(s).to_json() == s.to_json()
    True
    """
    prov = scenario.provenance
    return generate(prov["generator"], prov["seed"], **prov.get("params", {}))


__all__ = ["GENERATORS", "GeneratorError", "generate", "regenerate", "random_polygons", "door", "corridor", "zigzag",
           "bugtrap", "rooms", "occupancy_map", "default_width", "follow_the_leader", "DECIMALS", "NARROW_MAX_WIDTHS"]
