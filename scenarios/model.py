"""The scenario file format ``wsplan-scenario/1``: data model, validation, load and save.

Every problem with a file is reported as one :class:`ScenarioError` whose message names
the file, the field (``obstacles[2].polygon``) and the problem, so that a CLI can print it
on one line and exit with status 2.  Loading also checks the start and goal (collision,
self-collision, joint limits) with :func:`scenarios.world.check_endpoints`, the same
:class:`~scenarios.world.World` that judges paths, so a file that loads is a problem some
planner can be asked to solve.  Files are written atomically (:mod:`scenarios.io`).
"""

from __future__ import annotations

import json
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import shapely

from .io import atomic_write_text

FORMAT = "wsplan-scenario/1"
ROBOT_KINDS = ("planar_chain",)
BASE_KINDS = ("mobile", "fixed")


NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")  # scenario and family names (file names)

class ScenarioError(ValueError):
    """A scenario (or path) file is invalid.  ``str(err)`` is ``"<file>: <field>: <problem>"``."""

    def __init__(self, source: str | os.PathLike | None, field: str, problem: str):
        self.source = str(source) if source is not None else "<scenario>"
        self.field = field
        self.problem = problem
        super().__init__(f"{self.source}: {field}: {problem}" if field else f"{self.source}: {problem}")


@dataclass(frozen=True)
class Robot:
    """A planar chain of capsule links; key points are the ``n + 1`` link end points."""

    links: tuple[float, ...]
    width: float
    base: str = "mobile"
    joint_limits: tuple[tuple[float, float], ...] | None = None
    self_collision: bool = True
    kind: str = "planar_chain"

    @property
    def n_links(self) -> int:
        return len(self.links)

    @property
    def dof(self) -> int:
        """Length of a configuration ``[x, y, a1, ..., an]`` (the base stays in q when fixed)."""
        return 2 + len(self.links)

    @property
    def radius(self) -> float:
        """Radius of every capsule and key-point disc."""
        return self.width / 2.0

    @property
    def delta(self) -> float:
        """The motion-check resolution: no key point moves more than this between checked states."""
        return self.width / 4.0

    def to_json(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "links": list(self.links),
            "width": self.width,
            "base": self.base,
            "joint_limits": None if self.joint_limits is None else [list(p) for p in self.joint_limits],
            "self_collision": self.self_collision,
        }


@dataclass
class Scenario:
    """One planning problem: workspace box, polygonal obstacles, a robot, start and goal."""

    name: str
    bounds: tuple[float, float, float, float]
    obstacles: list[np.ndarray]  # each (k, 2), float64, as given in the file
    robot: Robot
    start: np.ndarray  # configuration q = [x, y, a1, ..., an]
    goal: np.ndarray
    tags: list[str] = field(default_factory=list)
    description: str = ""
    provenance: dict[str, Any] = field(default_factory=dict)
    source: str | None = None  # the file it was loaded from, for messages

    def to_json(self) -> dict[str, Any]:
        n = self.robot.n_links
        return {
            "format": FORMAT,
            "name": self.name,
            "tags": list(self.tags),
            "description": self.description,
            "bounds": [float(v) for v in self.bounds],
            "obstacles": [{"polygon": [[float(x), float(y)] for x, y in poly]} for poly in self.obstacles],
            "robot": self.robot.to_json(),
            "start": {"base": [float(v) for v in self.start[:2]], "angles": [float(v) for v in self.start[2 : 2 + n]]},
            "goal": {"base": [float(v) for v in self.goal[:2]], "angles": [float(v) for v in self.goal[2 : 2 + n]]},
            "provenance": self.provenance,
        }

    def obstacle_polygons(self) -> list[shapely.Polygon]:
        return [shapely.Polygon(p) for p in self.obstacles]


# ----------------------------------------------------------------------------- parsing


def _finite_number(value: Any, src, fld: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(src, fld, f"expected a number, got {json.dumps(value)[:40]}")
    try:
        v = float(value)
    except OverflowError:  # an integer literal beyond float range
        v = math.inf
    if not math.isfinite(v):
        raise ScenarioError(src, fld, f"must be finite, got {value}")
    return v


def _number_list(value: Any, src, fld: str, length: int | None = None) -> list[float]:
    if not isinstance(value, list):
        raise ScenarioError(src, fld, "expected a list of numbers")
    if length is not None and len(value) != length:
        raise ScenarioError(src, fld, f"expected {length} numbers, got {len(value)}")
    return [_finite_number(v, src, f"{fld}[{i}]") for i, v in enumerate(value)]


def _parse_polygon(value: Any, src, fld: str) -> np.ndarray:
    if not isinstance(value, list):
        raise ScenarioError(src, fld, "expected a list of [x, y] points")
    if len(value) < 3:
        raise ScenarioError(src, fld, f"a polygon needs at least 3 vertices, got {len(value)}")
    pts = []
    for i, p in enumerate(value):
        if not isinstance(p, list) or len(p) != 2:
            raise ScenarioError(src, f"{fld}[{i}]", "expected a 2-D point [x, y]")
        pts.append(_number_list(p, src, f"{fld}[{i}]", 2))
    arr = np.asarray(pts, dtype=float)
    # all vertices on one line: zero area (tested first: GEOS calls that a self-intersection)
    rel = arr - arr[0]
    far = rel[int(np.argmax(np.hypot(rel[:, 0], rel[:, 1])))]
    span2 = float(far @ far)
    if span2 == 0.0 or float(np.max(np.abs(rel[:, 0] * far[1] - rel[:, 1] * far[0]))) <= 1e-12 * span2:
        raise ScenarioError(src, fld, "polygon has zero area (all vertices on one line)")
    poly = shapely.Polygon(arr)
    if not poly.is_valid:
        raise ScenarioError(src, fld, f"polygon is not simple ({shapely.is_valid_reason(poly)})")
    if poly.area <= 1e-12:
        raise ScenarioError(src, fld, "polygon has zero area")
    return arr


SCENARIO_FIELDS = ("format", "name", "tags", "description", "bounds", "obstacles", "robot", "start", "goal",
                   "provenance")
ROBOT_FIELDS = ("kind", "links", "width", "base", "joint_limits", "self_collision")


def _known_fields(value: dict, known: tuple[str, ...], src, prefix: str) -> None:
    """A misspelt field would silently take its default (``self_colision``): refuse any field not known."""
    unknown = [k for k in value if k not in known]
    if unknown:
        raise ScenarioError(src, f"{prefix}{unknown[0]}", f"unknown field (known: {', '.join(known)})")


def _parse_robot(value: Any, src) -> Robot:
    if not isinstance(value, dict):
        raise ScenarioError(src, "robot", "missing or not an object")
    _known_fields(value, ROBOT_FIELDS, src, "robot.")
    kind = value.get("kind")
    if kind not in ROBOT_KINDS:
        raise ScenarioError(src, "robot.kind",
                            f"unknown robot kind {json.dumps(kind)}; known: {', '.join(ROBOT_KINDS)}")
    links = value.get("links")
    if not isinstance(links, list) or not links:
        raise ScenarioError(src, "robot.links", "expected a non-empty list of link lengths")
    lengths = _number_list(links, src, "robot.links")
    for i, length in enumerate(lengths):
        if length <= 0:
            raise ScenarioError(src, f"robot.links[{i}]", f"link length must be positive, got {length}")
    if "width" not in value:
        raise ScenarioError(src, "robot.width", "missing")
    width = _finite_number(value["width"], src, "robot.width")
    if width <= 0:
        raise ScenarioError(src, "robot.width", f"must be positive, got {width}")
    base = value.get("base", "mobile")
    if base not in BASE_KINDS:
        raise ScenarioError(src, "robot.base", f"unknown base {json.dumps(base)}; known: {', '.join(BASE_KINDS)}")
    limits = value.get("joint_limits")
    parsed_limits = None
    if limits is not None:
        if not isinstance(limits, list) or len(limits) != len(lengths) - 1:
            raise ScenarioError(
                src, "robot.joint_limits", f"expected null or {len(lengths) - 1} [lo, hi] pairs (one per joint a2..an)"
            )
        pairs = []
        for i, pair in enumerate(limits):
            lo, hi = _number_list(pair, src, f"robot.joint_limits[{i}]", 2)
            if lo > hi:
                raise ScenarioError(src, f"robot.joint_limits[{i}]", f"lo {lo} > hi {hi}")
            pairs.append((lo, hi))
        parsed_limits = tuple(pairs)
    self_collision = value.get("self_collision", True)
    if not isinstance(self_collision, bool):
        raise ScenarioError(src, "robot.self_collision", "expected true or false")
    return Robot(tuple(lengths), width, base, parsed_limits, self_collision, kind)


def _parse_state(value: Any, src, fld: str, n: int) -> np.ndarray:
    if not isinstance(value, dict):
        raise ScenarioError(src, fld, "missing or not an object with 'base' and 'angles'")
    _known_fields(value, ("base", "angles"), src, f"{fld}.")
    if "base" not in value:
        raise ScenarioError(src, f"{fld}.base", "missing")
    base = _number_list(value["base"], src, f"{fld}.base", 2)
    if "angles" not in value:
        raise ScenarioError(src, f"{fld}.angles", "missing")
    angles = value["angles"]
    if not isinstance(angles, list) or len(angles) != n:
        got = len(angles) if isinstance(angles, list) else "not a list"
        raise ScenarioError(src, f"{fld}.angles", f"expected {n} angles (one per link), got {got}")
    return np.asarray(base + _number_list(angles, src, f"{fld}.angles"), dtype=float)


def from_json(data: Any, source: str | os.PathLike | None = None, check_states: bool = True) -> Scenario:
    """Build and validate a scenario from parsed JSON.  Raises :class:`ScenarioError`.

    Examples
    --------
    >>> s = from_json({"format": FORMAT, "name": "open", "bounds": [0, 0, 4, 2], "obstacles": [],
    ...                "robot": {"kind": "planar_chain", "links": [0.5, 0.5], "width": 0.2},
    ...                "start": {"base": [0.5, 1], "angles": [0, 0]}, "goal": {"base": [2.5, 1], "angles": [0, 0]}})
    >>> s.robot.dof, s.goal.tolist()
    (4, [2.5, 1.0, 0.0, 0.0])
    >>> from_json({"format": FORMAT, "bounds": [0, 0, 4]}, "x.json")
    Traceback (most recent call last):
    ...
    scenarios.model.ScenarioError: x.json: bounds: ...
    """
    src = source
    if not isinstance(data, dict):
        raise ScenarioError(src, "", "top level must be a JSON object")
    fmt = data.get("format")
    if fmt is None:
        raise ScenarioError(src, "format", f"missing (expected {json.dumps(FORMAT)})")
    if fmt != FORMAT:
        raise ScenarioError(src, "format", f"unknown format {json.dumps(fmt)} (expected {json.dumps(FORMAT)})")
    _known_fields(data, SCENARIO_FIELDS, src, "")
    name = data.get("name", Path(str(source)).stem if source else "scenario")
    if not isinstance(name, str) or not NAME_PATTERN.match(name):
        # the name becomes file names in benchmark folders: no path separators, no leading dot
        raise ScenarioError(src, "name", f"expected a name of letters, digits, '_', '.', '-', got {name!r}")
    if "bounds" not in data:
        raise ScenarioError(src, "bounds", "missing")
    bounds = _number_list(data["bounds"], src, "bounds", 4)
    if bounds[0] >= bounds[2] or bounds[1] >= bounds[3]:
        raise ScenarioError(src, "bounds", "expected [xmin, ymin, xmax, ymax] with xmin < xmax and ymin < ymax")
    obstacles_raw = data.get("obstacles", [])
    if not isinstance(obstacles_raw, list):
        raise ScenarioError(src, "obstacles", "expected a list")
    obstacles = []
    for i, ob in enumerate(obstacles_raw):
        if not isinstance(ob, dict) or "polygon" not in ob:
            raise ScenarioError(src, f"obstacles[{i}]", "expected an object with a 'polygon'")
        _known_fields(ob, ("polygon",), src, f"obstacles[{i}].")
        obstacles.append(_parse_polygon(ob["polygon"], src, f"obstacles[{i}].polygon"))
    robot = _parse_robot(data.get("robot"), src)
    start = _parse_state(data.get("start"), src, "start", robot.n_links)
    goal = _parse_state(data.get("goal"), src, "goal", robot.n_links)
    tags = data.get("tags", [])
    if not isinstance(tags, list) or not all(isinstance(t, str) for t in tags):
        raise ScenarioError(src, "tags", "expected a list of strings")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ScenarioError(src, "description", "expected a string")
    provenance = data.get("provenance", {})
    if not isinstance(provenance, dict):
        raise ScenarioError(src, "provenance", "expected an object")
    scenario = Scenario(name, tuple(bounds), obstacles, robot, start, goal, tags, description, provenance,
                        None if source is None else str(source))
    if robot.base == "fixed" and not np.allclose(start[:2], goal[:2]):
        raise ScenarioError(src, "goal.base", "a fixed base must have the same base position in start and goal")
    if check_states:
        from .world import check_endpoints  # the judge's own checker, imported only when states are checked

        check_endpoints(scenario)
    return scenario


def loads(text: str | bytes, source: str | os.PathLike | None = None) -> Scenario:
    """Parse and validate the text of a scenario file (``source`` names it in messages); raises :class:`ScenarioError`.

    Examples
    --------
    >>> loads('{"format": "wsplan-scenario/1", "name": "open", "bounds": [0, 0, 4, 2], "obstacles": [],'
    ...       ' "robot": {"kind": "planar_chain", "links": [1.0], "width": 0.2},'
    ...       ' "start": {"base": [0.5, 1], "angles": [0]},'
    ...       ' "goal": {"base": [2.5, 1], "angles": [3.14]}}').robot
    Robot(links=(1.0,), width=0.2, base='mobile', joint_limits=None, self_collision=True, kind='planar_chain')
    >>> loads("{", "broken.json")
    Traceback (most recent call last):
    ...
    scenarios.model.ScenarioError: broken.json: not valid JSON (line 1, column 2: ...)
    """
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ScenarioError(source, "", f"not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    if not text.strip():
        raise ScenarioError(source, "", "file is empty")
    try:
        data = json.loads(text)  # NaN/Infinity parse to floats and are rejected field by field
    except json.JSONDecodeError as exc:
        raise ScenarioError(source, "", f"not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})") from None
    except RecursionError:
        raise ScenarioError(source, "", "not valid JSON (nested too deeply)") from None
    return from_json(data, source)


def load(path: str | os.PathLike) -> Scenario:
    """Load and validate a scenario file; raises :class:`ScenarioError` for any problem.

    Examples
    --------
    >>> from scenarios.suites import SUITES_DIR
    >>> s = load(SUITES_DIR / "smoke" / "smoke_door_4r.json")
    >>> s.name, s.robot.n_links, s.tags
    ('smoke_door_4r', 4, ['door', 'open'])
    """
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise ScenarioError(path, "", f"cannot read file ({exc.strerror})") from None
    return loads(raw, path)


def dumps(scenario: Scenario) -> str:
    """The file text of ``scenario``: indented JSON, floats written so that they read back exactly.

    Examples
    --------
    >>> from scenarios.suites import SUITES_DIR
    >>> s = load(SUITES_DIR / "smoke" / "smoke_open_rod.json")
    >>> loads(dumps(s)).to_json() == s.to_json()  # exact round trip
    True
    """
    # repr-exact floats: json writes the shortest representation that round-trips exactly.
    return json.dumps(scenario.to_json(), indent=1) + "\n"


def save(scenario: Scenario, path: str | os.PathLike) -> None:
    """Write a scenario file atomically; ``load(save(s))`` reproduces ``s`` exactly.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from scenarios.suites import SUITES_DIR
    >>> s = load(SUITES_DIR / "smoke" / "smoke_open_rod.json")
    >>> save(s, pathlib.Path(tempfile.mkdtemp()) / "copy.json")
    """
    atomic_write_text(path, dumps(scenario))
