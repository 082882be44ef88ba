"""Scenario families ``wsplan-family/1``: one generator, fixed parameters, a range of seeds.

A family file describes many generated instances at once::

    {"format": "wsplan-family/1", "name": "door_4r", "generator": "door",
     "params": {"links": 4, "width": 0.2, "link_length": 0.9},
     "seeds": {"first": 1000, "count": 50}, "tags": ["narrow_passage"], "description": "..."}

Files named ``*.family.json`` sit in suite folders beside plain scenario files.  Expansion is
deterministic: seed ``s`` of family ``f`` is ``generate(generator, s, name=f"{f}_{s}", **params)``
with the family's tags added, and ``provenance.family`` set to the family's name, so the instance
file of a seed is the same bytes on every machine.  A seed for which the generator cannot build a
valid instance is kept as a :class:`SkippedSeed` with the generator's reason: callers report it,
nobody drops it silently.

Every problem with a family file is one :class:`~scenarios.model.ScenarioError` naming the file
and the field (``params.links``, ``seeds.count``).
"""

from __future__ import annotations

import inspect
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .model import NAME_PATTERN, Scenario, ScenarioError, dumps

FAMILY_FORMAT = "wsplan-family/1"
FAMILY_SUFFIX = ".family.json"
MAX_COUNT = 100_000  # instances per family: a bigger count is a typo, not a benchmark
MAX_SEED = 2**63 - 1  # numpy's default_rng takes any non-negative int; keep seeds to int64 for CSV tools
MAX_LINKS = 20
FIELDS = ("format", "name", "generator", "params", "seeds", "tags", "description")
SET_BY_FAMILY = ("seed", "name")  # generator arguments the family itself decides


@dataclass(frozen=True)
class Family:
    """A parsed, validated family file."""

    name: str
    generator: str
    params: dict[str, Any]
    first_seed: int
    count: int
    tags: tuple[str, ...] = ()
    description: str = ""
    source: str | None = None

    @property
    def seeds(self) -> range:
        return range(self.first_seed, self.first_seed + self.count)

    def instance_name(self, seed: int) -> str:
        return f"{self.name}_{seed}"


@dataclass(frozen=True)
class Instance:
    """One built instance of a family: the scenario and its exact file text."""

    family: str
    seed: int
    scenario: Scenario
    text: str


@dataclass(frozen=True)
class SkippedSeed:
    """A seed whose generator could not build a valid instance, with the generator's reason."""

    family: str
    seed: int
    reason: str

    def to_json(self) -> dict[str, Any]:
        return {"family": self.family, "seed": self.seed, "reason": self.reason}


@dataclass
class Expansion:
    """What a family (or several) expanded to: built instances and skipped seeds, in seed order."""

    instances: list[Instance] = field(default_factory=list)
    skipped: list[SkippedSeed] = field(default_factory=list)


# ----------------------------------------------------------------------------- parsing


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_common_params(params: dict[str, Any], src) -> None:
    """The robot parameters every generator shares, checked here so a typo fails the file, not each seed."""
    if "links" in params and not (_is_int(params["links"]) and 1 <= params["links"] <= MAX_LINKS):
        raise ScenarioError(src, "params.links", f"expected an integer from 1 to {MAX_LINKS}, got {params['links']!r}")
    if "base" in params and params["base"] not in ("mobile", "fixed"):
        raise ScenarioError(src, "params.base", f"expected 'mobile' or 'fixed', got {params['base']!r}")
    for key in ("width", "link_length"):
        if key in params and params[key] is not None and not (_is_number(params[key]) and params[key] > 0):
            raise ScenarioError(src, f"params.{key}", f"expected a positive number, got {params[key]!r}")


def family_from_json(data: Any, source: str | os.PathLike | None = None) -> Family:
    """Validate a decoded family file field by field; raises :class:`ScenarioError`.

    Examples
    --------
    >>> family = family_from_json({"format": FAMILY_FORMAT, "name": "open_2r", "generator": "random_polygons",
    ...                              "params": {"links": 2, "count": 2}, "seeds": {"first": 0, "count": 2}})
    >>> family.seeds, family.instance_name(1)
    (range(0, 2), 'open_2r_1')
    >>> family_from_json({"format": FAMILY_FORMAT, "name": "x", "generator": "nope"}, "x.family.json")
    Traceback (most recent call last):
    ...
    scenarios.model.ScenarioError: x.family.json: generator: unknown generator 'nope' (known: ...)
    """
    from .generators import GENERATORS, GeneratorError, check_params

    src = str(source) if source is not None else "<family>"
    if not isinstance(data, dict):
        raise ScenarioError(src, "", "expected a JSON object")
    unknown = sorted(set(data) - set(FIELDS))
    if unknown:
        raise ScenarioError(src, unknown[0], f"unknown field (known: {', '.join(FIELDS)})")
    if data.get("format") != FAMILY_FORMAT:
        raise ScenarioError(src, "format", f"expected {FAMILY_FORMAT!r}, got {data.get('format')!r}")
    name = data.get("name")
    if not isinstance(name, str) or not NAME_PATTERN.match(name):
        raise ScenarioError(src, "name", f"expected a name of letters, digits, '_', '.', '-', got {name!r}")
    generator = data.get("generator")
    if generator not in GENERATORS:
        raise ScenarioError(src, "generator", f"unknown generator {generator!r} (known: {', '.join(GENERATORS)})")
    params = data.get("params", {})
    if not isinstance(params, dict):
        raise ScenarioError(src, "params", "expected an object of generator parameters")
    accepted = [p for p in inspect.signature(GENERATORS[generator]).parameters if p not in SET_BY_FAMILY]
    for key in params:
        if key in SET_BY_FAMILY:
            raise ScenarioError(src, f"params.{key}", "set by the family (seeds and name), not a parameter")
        if key not in accepted:
            raise ScenarioError(src, f"params.{key}",
                                f"{generator} has no such parameter (accepted: {', '.join(accepted)})")
    _check_common_params(params, src)
    try:
        check_params(generator, params)  # each value of the type the generator declares
    except GeneratorError as exc:
        raise ScenarioError(src, "params", str(exc)) from None
    _check_files(GENERATORS[generator], params, src)
    if "tags" in params and not (isinstance(params["tags"], list) and all(isinstance(t, str) for t in params["tags"])):
        raise ScenarioError(src, "params.tags", "expected a list of strings")
    seeds = data.get("seeds")
    if not isinstance(seeds, dict):
        raise ScenarioError(src, "seeds", 'expected an object {"first": <seed>, "count": <instances>}')
    extra = sorted(set(seeds) - {"first", "count"})
    if extra:
        raise ScenarioError(src, f"seeds.{extra[0]}", "unknown field (known: first, count)")
    first, count = seeds.get("first"), seeds.get("count")
    if not _is_int(first) or first < 0:
        raise ScenarioError(src, "seeds.first", f"expected a non-negative integer seed, got {first!r}")
    if not _is_int(count) or not 1 <= count <= MAX_COUNT:
        raise ScenarioError(src, "seeds.count", f"expected an integer from 1 to {MAX_COUNT}, got {count!r}")
    if first + count - 1 > MAX_SEED:
        raise ScenarioError(src, "seeds", f"the last seed {first + count - 1} exceeds {MAX_SEED}")
    tags = data.get("tags", [])
    if not isinstance(tags, list) or not all(isinstance(t, str) and t for t in tags):
        raise ScenarioError(src, "tags", "expected a list of non-empty strings")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ScenarioError(src, "description", "expected a string")
    return Family(name, generator, dict(params), first, count, tuple(tags), description, src)


def resolve_paths(generator, params: dict[str, Any], source: str | None) -> dict[str, Any]:
    """``params`` with the generator's file parameters (its ``path_params``, e.g. the ``map`` of the
    map generator) resolved against the family file's folder when relative.

    Examples
    --------
    >>> from scenarios.generators import GENERATORS
    >>> resolve_paths(GENERATORS["map"], {"map": "office.yaml"}, "suite/f.family.json")["map"]
    'suite/office.yaml'
    """
    out = dict(params)
    folder = Path(source).parent if source and not source.startswith("<") else Path(".")
    for key in getattr(generator, "path_params", ()):
        if isinstance(out.get(key), str) and not os.path.isabs(out[key]):
            out[key] = str(folder / out[key])
    return out


def _check_files(generator, params: dict[str, Any], src: str) -> None:
    """A generator's file parameters must name readable files that it accepts (its ``check_params``
    hook reads them once), so that a bad file fails the family, not each of its seeds."""
    resolved = resolve_paths(generator, params, src)
    for key in getattr(generator, "path_params", ()):
        if key in params and (not isinstance(params[key], str) or not Path(resolved[key]).is_file()):
            raise ScenarioError(src, f"params.{key}", f"no such file: {resolved[key]}")
    check = getattr(generator, "check_params", None)
    if check is not None:
        try:
            check(resolved)
        except ScenarioError as exc:
            raise ScenarioError(src, f"params.{getattr(generator, 'path_params', ('',))[0]}", str(exc)) from None


def load_family(path: str | os.PathLike) -> Family:
    """Load and validate a family file; raises :class:`ScenarioError` for any problem.

    Examples
    --------
    >>> from scenarios.suites import SUITES_DIR
    >>> family = load_family(SUITES_DIR / "families" / "rp_open_4r.family.json")
    >>> family.generator, family.params["links"], len(family.seeds)
    ('random_polygons', 4, 100)
    """
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(path, "", f"cannot read file ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(path, "", f"not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ScenarioError(path, "", f"not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})") from None
    return family_from_json(data, path)


def is_family_file(path: str | os.PathLike) -> bool:
    """Whether ``path`` names a family file (``*.family.json``) rather than a scenario file.

    Examples
    --------
    >>> is_family_file("suite/rp_open_4r.family.json"), is_family_file("suite/door_4r.json")
    (True, False)
    """
    return str(path).endswith(FAMILY_SUFFIX)


# ----------------------------------------------------------------------------- expansion


def build_instance(family: Family, seed: int) -> Instance | SkippedSeed:
    """Seed ``seed`` of ``family``: the instance, or why the generator could not build one.

    Examples
    --------
    >>> family = family_from_json({"format": FAMILY_FORMAT, "name": "open_2r", "generator": "random_polygons",
    ...                              "params": {"links": 2, "count": 2}, "seeds": {"first": 0, "count": 2}})
    >>> instance = build_instance(family, 0)
    >>> instance.scenario.name, instance.scenario.provenance["family"], instance.text == dumps(instance.scenario)
    ('open_2r_0', 'open_2r', True)
    """
    from .generators import GENERATORS, GeneratorError, generate

    params = resolve_paths(GENERATORS[family.generator], family.params, family.source)
    params["tags"] = sorted(set(params.get("tags", [])) | set(family.tags))
    try:
        scenario = generate(family.generator, seed, name=family.instance_name(seed), **params)
    except (GeneratorError, ScenarioError) as exc:  # ScenarioError: the generated file failed its own validation
        return SkippedSeed(family.name, seed, str(exc).replace("\n", " "))
    # the file parameters as the family file gives them, so the instance is the same bytes wherever it lives
    recorded = {**scenario.provenance.get("params", {}),
                **{k: family.params[k] for k in getattr(GENERATORS[family.generator], "path_params", ())
                   if k in family.params}}
    scenario.provenance = {**scenario.provenance, "params": recorded, "family": family.name}
    return Instance(family.name, seed, scenario, dumps(scenario))


def expand(family: Family, seeds: range | None = None) -> Expansion:
    """Every seed of the family (or the given sub-range) in order: built instances and skipped seeds.

    Examples
    --------
    >>> family = family_from_json({"format": FAMILY_FORMAT, "name": "open_2r", "generator": "random_polygons",
    ...                              "params": {"links": 2, "count": 2}, "seeds": {"first": 0, "count": 2}})
    >>> expansion = expand(family)
    >>> [i.scenario.name for i in expansion.instances], expansion.skipped
    (['open_2r_0', 'open_2r_1'], [])
    """
    out = Expansion()
    for seed in family.seeds if seeds is None else seeds:
        item = build_instance(family, seed)
        (out.skipped if isinstance(item, SkippedSeed) else out.instances).append(item)
    return out


__all__ = ["FAMILY_FORMAT", "FAMILY_SUFFIX", "MAX_COUNT", "Family", "Instance", "SkippedSeed", "Expansion",
           "family_from_json", "load_family", "is_family_file", "build_instance", "expand", "resolve_paths"]
