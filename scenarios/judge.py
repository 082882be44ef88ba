"""The path judge and the path metrics of DESIGN.md, applied to every planner alike.

A path is a sequence of configuration waypoints; the motion between consecutive waypoints is
linear in q (wrapping angles the short way round).  The judge checks it twice:

* at its samples: states so close that no key point moves more than delta = width / 4
  (:meth:`PlanarChain.densify`), the rule of DESIGN.md;
* everywhere in between: every motion must be *certified* free of collision by conservative
  advancement (:meth:`World.certify_motion`), since two valid samples do not make the robot
  valid between them.

A path is valid only when both hold.  Nothing a planner says about its own path is trusted:
``validate_path`` decides.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .geometry import disc_roadmap
from .io import atomic_write_text, dumps_json
from .model import Scenario, ScenarioError
from .robot import wrap_angle
from .world import World

ENDPOINT_TOL = 1e-6
PATH_FORMAT = "wsplan-path/1"


@dataclass
class Verdict:
    """The judge's verdict on a path.

    ``valid`` is the verdict: every sample state valid *and* every motion certified.
    ``sample_valid`` says whether the samples alone pass (the rule before certification), so a
    report can count the paths that are valid at the samples but collide or touch between them;
    ``certified`` whether every motion is certified (False when the samples already fail).
    ``first_bad_index`` is the waypoint that starts the first invalid or uncertified motion (or
    the bad waypoint).
    """

    valid: bool
    reason: str
    first_bad_index: int | None
    dense_states: int
    sample_valid: bool = False
    certified: bool = False

    def to_json(self) -> dict[str, Any]:
        return {"valid": self.valid, "reason": self.reason, "first_bad_index": self.first_bad_index,
                "dense_states": self.dense_states, "sample_valid": self.sample_valid, "certified": self.certified}


def same_state(world: World, qa: np.ndarray, qb: np.ndarray, tol: float = ENDPOINT_TOL) -> bool:
    """Equal configurations, angles that wrap compared modulo 2 pi.

    Examples
    --------
    >>> import numpy as np
    >>> from scenarios import Robot, Scenario
    >>> s = Scenario("open", (0, 0, 4, 2), [], Robot((0.5, 0.5), 0.2), np.r_[0.5, 1, 0, 0], np.r_[2.5, 1, 0, 0])
    >>> from scenarios import World
    >>> same_state(World(s), s.start, s.start + np.r_[0, 0, 2 * np.pi, 0])  # one full turn of link 1
    True
    """
    return bool(np.max(np.abs(world.chain.motion_delta(qa, qb))) <= tol)


def validate_path(scenario: Scenario, waypoints, world: World | None = None) -> Verdict:
    """Judge a path: shape, endpoints (start first, goal last), fixed base, every dense state
    valid, every motion certified.

    Examples
    --------
    >>> import numpy as np
    >>> from scenarios import Robot, Scenario
    >>> s = Scenario("open", (0, 0, 4, 2), [], Robot((0.5, 0.5), 0.2), np.r_[0.5, 1, 0, 0], np.r_[2.5, 1, 0, 0])
    >>> validate_path(s, [s.start, s.goal]).valid
    True
    >>> validate_path(s, [s.start, s.start]).reason
    'last waypoint is not the goal'
    """
    world = world or World(scenario)
    try:
        W = np.asarray(waypoints, dtype=float)
    except (TypeError, ValueError):
        return Verdict(False, "waypoints are not a numeric array", None, 0)
    dof = scenario.robot.dof
    if W.ndim != 2 or W.shape[1] != dof or len(W) < 1:
        return Verdict(False, f"waypoints must be an N x {dof} array, got shape {W.shape}", None, 0)
    if not np.all(np.isfinite(W)):
        return Verdict(False, "waypoints contain non-finite values", int(np.flatnonzero(~np.isfinite(W).all(1))[0]), 0)
    if not same_state(world, W[0], scenario.start):
        return Verdict(False, "first waypoint is not the start", 0, 0)
    if not same_state(world, W[-1], scenario.goal):
        return Verdict(False, "last waypoint is not the goal", len(W) - 1, 0)
    if scenario.robot.base == "fixed":
        moved = np.flatnonzero(np.max(np.abs(W[:, :2] - scenario.start[:2]), axis=1) > ENDPOINT_TOL)
        if len(moved):
            return Verdict(False, "the fixed base moves", int(moved[0]), 0)
    chain = world.chain
    counts = chain.steps_for(W[:-1], W[1:]) if len(W) > 1 else np.zeros(0, dtype=int)
    dense = chain.densify(W)
    ok = world.is_valid_batch(dense)
    if not ok.all():
        first = int(np.flatnonzero(~ok)[0])
        seg = int(np.searchsorted(np.cumsum(counts), first, side="right")) if len(counts) else 0
        seg = min(seg, max(len(W) - 2, 0))
        reason = world.invalid_reason(dense[first]) or "invalid state"
        return Verdict(False, f"state {first} of {len(dense)} (motion {seg} -> {seg + 1}): {reason}", seg, len(dense))
    for k in range(len(W) - 1):
        cert = world.certify_motion(W[k], W[k + 1])
        if not cert.certified:
            return Verdict(False, f"motion {k} -> {k + 1} is not certified: {cert.reason}", k, len(dense),
                           sample_valid=True)
    return Verdict(True, "ok", None, len(dense), sample_valid=True, certified=True)


# ----------------------------------------------------------------------------- metrics


def sweep_length(scenario: Scenario, waypoints, world: World | None = None) -> float:
    """Sum over key points of the distance each travels along the densely interpolated path.

    Examples
    --------
    >>> import numpy as np
    >>> from scenarios import Robot, Scenario
    >>> s = Scenario("open", (0, 0, 4, 2), [], Robot((0.5, 0.5), 0.2), np.r_[0.5, 1, 0, 0], np.r_[2.5, 1, 0, 0])
    >>> round(sweep_length(s, [s.start, s.goal]), 9)  # three key points, 2 units each
    6.0
    """
    world = world or World(scenario)
    P = world.chain.keypoints(world.chain.densify(waypoints))
    return float(np.linalg.norm(np.diff(P, axis=0), axis=2).sum())


def keypoint_lower_bounds(scenario: Scenario) -> np.ndarray:
    """Per key point, the shortest path length of its disc (radius width/2) from start to goal.

    Examples
    --------
    >>> import numpy as np
    >>> from scenarios import Robot, Scenario
    >>> s = Scenario("open", (0, 0, 4, 2), [], Robot((0.5, 0.5), 0.2), np.r_[0.5, 1, 0, 0], np.r_[2.5, 1, 0, 0])
    >>> keypoint_lower_bounds(s).round(9)
    array([2., 2., 2.])
    """
    chain = World(scenario).chain
    ps = chain.keypoints(scenario.start)[0]
    pg = chain.keypoints(scenario.goal)[0]
    roadmap = disc_roadmap(scenario, conservative=False)
    return np.array([roadmap.shortest_path(a, b)[0] for a, b in zip(ps, pg)])


def lower_bound(scenario: Scenario) -> float:
    """A true lower bound on ``sweep_length`` of any valid path (inf when some disc cannot reach).

    Examples
    --------
    >>> import numpy as np
    >>> from scenarios import Robot, Scenario
    >>> s = Scenario("open", (0, 0, 4, 2), [], Robot((0.5, 0.5), 0.2), np.r_[0.5, 1, 0, 0], np.r_[2.5, 1, 0, 0])
    >>> round(lower_bound(s), 9)
    6.0
    """
    return float(keypoint_lower_bounds(scenario).sum())


def cspace_length(scenario: Scenario, waypoints, world: World | None = None) -> float:
    """Euclidean length in configuration space (wrapping angles the short way round).

    Examples
    --------
    >>> import numpy as np
    >>> from scenarios import Robot, Scenario
    >>> s = Scenario("open", (0, 0, 4, 2), [], Robot((0.5, 0.5), 0.2), np.r_[0.5, 1, 0, 0], np.r_[2.5, 1, 0, 0])
    >>> round(cspace_length(s, [s.start, s.goal]), 9)
    2.0
    """
    world = world or World(scenario)
    W = np.atleast_2d(np.asarray(waypoints, dtype=float))
    if len(W) < 2:
        return 0.0
    return float(np.linalg.norm(world.chain.motion_delta(W[:-1], W[1:]), axis=1).sum())


def min_clearance(scenario: Scenario, waypoints, world: World | None = None) -> float:
    """Smallest signed clearance of the robot over the densely interpolated path (< 0: it collides).

    Examples
    --------
    >>> import numpy as np
    >>> from scenarios import Robot, Scenario
    >>> s = Scenario("open", (0, 0, 4, 2), [], Robot((0.5, 0.5), 0.2), np.r_[0.5, 1, 0, 0], np.r_[2.5, 1, 0, 0])
    >>> round(min_clearance(s, [s.start, s.goal]), 6)  # at the start: the base is 0.5 from the wall x = 0
    0.4
    """
    world = world or World(scenario)
    return float(np.min(world.clearance_batch(world.chain.densify(waypoints))))


def path_metrics(scenario: Scenario, waypoints, world: World | None = None) -> dict[str, float]:
    """The per-path metrics of DESIGN.md for a judged-valid path.

    Examples
    --------
    >>> import numpy as np
    >>> from scenarios import Robot, Scenario
    >>> s = Scenario("open", (0, 0, 4, 2), [], Robot((0.5, 0.5), 0.2), np.r_[0.5, 1, 0, 0], np.r_[2.5, 1, 0, 0])
    >>> m = path_metrics(s, [s.start, s.goal])
    >>> round(m["quality"], 6), m["waypoints"]
    (1.0, 2)
    """
    world = world or World(scenario)
    sweep = sweep_length(scenario, waypoints, world)
    lb = lower_bound(scenario)
    return {
        "sweep_length": sweep,
        "lower_bound": lb,
        "quality": sweep / lb if lb > 0 and math.isfinite(lb) else math.nan,
        "cspace_length": cspace_length(scenario, waypoints, world),
        "min_clearance": min_clearance(scenario, waypoints, world),
        "waypoints": int(len(np.atleast_2d(waypoints))),
    }


# ----------------------------------------------------------------------------- path files


@dataclass
class PathFile:
    scenario: str
    planner: str
    solved: bool
    waypoints: np.ndarray
    stats: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {"format": PATH_FORMAT, "scenario": self.scenario, "planner": self.planner, "solved": self.solved,
                "waypoints": np.asarray(self.waypoints, dtype=float).tolist(), "stats": self.stats}


def save_path(path_file: PathFile, path: str | os.PathLike) -> None:
    """Write a ``wsplan-path/1`` file atomically (non-finite stats as null, :mod:`scenarios.io`).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> file = pathlib.Path(tempfile.mkdtemp()) / "p.json"
    >>> W = np.array([[0.5, 1, 0, 0], [2.5, 1, 0, 0]])
    >>> save_path(PathFile("open", "rrt", True, W, {"ratio": float("inf")}), file)
    >>> load_path(file).stats  # non-finite numbers are written as null
    {'ratio': None}
    """
    atomic_write_text(path, dumps_json(path_file.to_json()) + "\n")


def load_path(path: str | os.PathLike) -> PathFile:
    """Load a ``wsplan-path/1`` file; raises :class:`ScenarioError` naming file and field.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> file = pathlib.Path(tempfile.mkdtemp()) / "p.json"
    >>> _ = file.write_text('{"format": "wsplan-path/1", "waypoints": [[0, 0, 0]], "solved": "yes"}')
    >>> load_path(file)
    Traceback (most recent call last):
    ...
    scenarios.model.ScenarioError: .../p.json: solved: expected true or false
    """
    try:
        text = open(path, "rb").read().decode("utf-8")
        data = json.loads(text)
    except OSError as exc:
        raise ScenarioError(path, "", f"cannot read file ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise ScenarioError(path, "", "not UTF-8 text") from None
    except json.JSONDecodeError as exc:
        raise ScenarioError(path, "", f"not valid JSON (line {exc.lineno}: {exc.msg})") from None
    except (RecursionError, OverflowError):
        raise ScenarioError(path, "", "not valid JSON (nested too deeply or a number out of range)") from None
    if not isinstance(data, dict):
        raise ScenarioError(path, "", "top level must be a JSON object")
    if data.get("format") != PATH_FORMAT:
        raise ScenarioError(path, "format", f"expected {json.dumps(PATH_FORMAT)}, got {json.dumps(data.get('format'))}")
    wp = data.get("waypoints")
    if not isinstance(wp, list) or not wp or not all(isinstance(r, list) for r in wp):
        raise ScenarioError(path, "waypoints", "expected a non-empty list of configurations")
    width = len(wp[0])
    for i, row in enumerate(wp):
        if len(row) != width or not row:
            raise ScenarioError(path, f"waypoints[{i}]", f"expected {width} numbers like waypoints[0], got {len(row)}")
        for j, v in enumerate(row):
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ScenarioError(path, f"waypoints[{i}][{j}]", f"expected a number, got {json.dumps(v)[:40]}")
            try:
                finite = math.isfinite(float(v))
            except OverflowError:  # an integer beyond float range
                finite = False
            if not finite:
                raise ScenarioError(path, f"waypoints[{i}][{j}]", f"must be finite, got {v}")
    W = np.asarray(wp, dtype=float)
    solved = data.get("solved", False)
    if not isinstance(solved, bool):
        raise ScenarioError(path, "solved", "expected true or false")
    stats = data.get("stats", {})
    return PathFile(str(data.get("scenario", "")), str(data.get("planner", "")), solved, W,
                    stats if isinstance(stats, dict) else {})


__all__ = ["Verdict", "validate_path", "sweep_length", "lower_bound", "keypoint_lower_bounds", "cspace_length",
           "min_clearance", "path_metrics", "PathFile", "save_path", "load_path", "same_state", "wrap_angle"]
