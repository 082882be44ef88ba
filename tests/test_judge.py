"""The path judge, the metrics of DESIGN.md and path files ``wsplan-path/1``."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import shapely
from reference_geometry import door, ref_keypoints, ref_margin, robot_json, scenario_json

from scenarios import (
    PathFile,
    ScenarioError,
    World,
    cspace_length,
    disc_roadmap,
    from_json,
    keypoint_lower_bounds,
    load_path,
    lower_bound,
    min_clearance,
    path_metrics,
    save_path,
    sweep_length,
    validate_path,
)
from scenarios.geometry import grow_radius


@pytest.fixture(scope="module")
def door_sc():
    sc = door(4)
    sc.goal = np.array([7.0, 4.0, 0.0, -0.2, 0.4, -0.2])
    sc.start = np.array([1.0, 4.0, 0.0, 0.3, -0.3, 0.2])
    return sc


def door_path(sc):
    """By hand: straighten, slide straight through the door at y = 4, bend into the goal."""
    return np.array([sc.start, [1.0, 4.0, 0, 0, 0, 0], [7.0, 4.0, 0, 0, 0, 0], sc.goal])


def test_accepts_a_valid_path(door_sc):
    W = door_path(door_sc)
    v = validate_path(door_sc, W)
    assert v.valid and v.reason == "ok" and v.first_bad_index is None
    dense = World(door_sc).chain.densify(W)
    assert v.dense_states == len(dense)
    # every judged state is valid by the independent reference too
    assert min(ref_margin(door_sc, q) for q in dense) > 0
    # angles equal modulo 2 pi still match the start and goal
    W2 = W.copy()
    W2[0, 2] += 2 * math.pi
    W2[-1, 3] -= 2 * math.pi
    assert validate_path(door_sc, W2).valid


def test_wrong_start_and_goal(door_sc):
    W = door_path(door_sc)
    bad = W.copy()
    bad[0, 0] += 1e-3
    v = validate_path(door_sc, bad)
    assert not v.valid and "start" in v.reason and v.first_bad_index == 0
    bad = W.copy()
    bad[-1, 4] += 1e-3
    v = validate_path(door_sc, bad)
    assert not v.valid and "goal" in v.reason and v.first_bad_index == len(W) - 1


def test_dense_check_catches_a_jump_through_a_thin_wall():
    wall = [[6.0, 0.0], [6.02, 0.0], [6.02, 8.0], [6.0, 8.0]]
    sc = from_json(scenario_json([wall], robot_json([0.9] * 4), [1.0, 4.0, 0, 0, 0, 0], [8.0, 4.0, 0, 0, 0, 0]))
    W = np.array([sc.start, [2.0, 4.0, 0, 0, 0, 0], [6.2, 4.0, 0, 0, 0, 0], sc.goal])
    world = World(sc)
    assert world.is_valid_batch(W).all()  # every waypoint is valid: only the motion 1 -> 2 is not
    v = validate_path(sc, W)
    assert not v.valid and v.first_bad_index == 1
    assert "motion 1 -> 2" in v.reason and "collides with obstacles[0]" in v.reason
    assert not world.check_motion(W[1], W[2]) and world.check_motion(W[0], W[1])


@pytest.mark.parametrize("W, words", [
    ([[1.0, 4.0, 0, 0.3, -0.3, math.nan], [7.0, 4.0, 0, -0.2, 0.4, -0.2]], "non-finite"),
    ([[1.0, 4.0, 0, 0.3, -0.3, 0.2], [7.0, 4.0, math.inf, -0.2, 0.4, -0.2]], "non-finite"),
    ([[1.0, 4.0, 0, 0.3, -0.3]], "N x 6"),
    ([1.0, 4.0, 0, 0.3, -0.3, 0.2], "N x 6"),
    (np.zeros((0, 6)), "N x 6"),
    ([["a", 4.0, 0, 0.3, -0.3, 0.2]], "numeric"),
    ([[1.0, 4.0, 0, 0.3], [1.0, 4.0]], "numeric"),
])
def test_rejects_malformed_waypoints(door_sc, W, words):
    v = validate_path(door_sc, W)
    assert not v.valid and words in v.reason


def test_fixed_base_must_not_move():
    sc = from_json(scenario_json([], robot_json([0.9] * 3, base="fixed"), [6, 4, 0, 0, 0], [6, 4, 1.0, 0, 0]))
    assert validate_path(sc, [sc.start, sc.goal]).valid
    v = validate_path(sc, [sc.start, [6.5, 4, 0.5, 0, 0], sc.goal])
    assert not v.valid and "fixed base" in v.reason and v.first_bad_index == 1


def test_single_waypoint_path_when_start_is_goal():
    sc = from_json(scenario_json([], robot_json([0.9] * 3), [6, 4, 0, 0, 0], [6, 4, 0, 0, 0]))
    v = validate_path(sc, [sc.start])
    assert v.valid and v.dense_states == 1
    assert sweep_length(sc, [sc.start]) == 0.0 and lower_bound(sc) == 0.0


# ----------------------------------------------------------------------------- metrics


def _open_scenario(rng, n=4):
    """Open space with start and goal far from the walls (so every straight disc path is free)."""
    def q():
        return np.r_[rng.uniform(20, 30, 2), rng.uniform(-math.pi, math.pi), rng.uniform(-1.0, 1.0, n - 1)]

    return from_json(scenario_json([], robot_json([0.7] * n), q(), q(), bounds=(0, 0, 50, 50)))


def test_lower_bound_is_the_straight_line_sum_in_open_space():
    rng = np.random.default_rng(0)
    for _ in range(10):
        sc = _open_scenario(rng)
        ps = ref_keypoints(sc.robot.links, sc.start)
        pg = ref_keypoints(sc.robot.links, sc.goal)
        straight = [abs(b - a) for a, b in zip(ps, pg)]
        assert keypoint_lower_bounds(sc) == pytest.approx(straight, abs=1e-9)
        assert lower_bound(sc) == pytest.approx(sum(straight), abs=1e-9)


def test_lower_bound_never_exceeds_sweep_length_of_valid_paths(door_sc):
    rng = np.random.default_rng(1)
    checked = 0
    for _ in range(15):
        sc = _open_scenario(rng)
        W = np.array([sc.start, sc.goal])
        if not validate_path(sc, W).valid:  # a straight motion may self-collide
            continue
        checked += 1
        assert lower_bound(sc) <= sweep_length(sc, W) + 1e-9
        # sweep length of a straight motion is at least every key point's chord
        assert sweep_length(sc, W) >= lower_bound(sc) - 1e-9
    assert checked >= 5
    W = door_path(door_sc)
    assert validate_path(door_sc, W).valid
    lb, sweep = lower_bound(door_sc), sweep_length(door_sc, W)
    assert 0 < lb <= sweep
    # every key point detours through the door, so the bound is more than the straight chords
    chords = sum(abs(b - a) for a, b in zip(ref_keypoints(door_sc.robot.links, door_sc.start),
                                            ref_keypoints(door_sc.robot.links, door_sc.goal)))
    assert lb >= chords - 1e-9


def test_sweep_length_by_hand():
    sc = from_json(scenario_json([], robot_json([1.0, 1.0]), [2, 2, 0, 0], [5, 2, 0, 0]))
    W = np.array([sc.start, sc.goal])
    assert sweep_length(sc, W) == pytest.approx(3 * 3.0)  # three key points, 3 each
    assert cspace_length(sc, W) == pytest.approx(3.0)
    # rotating a rod of length 2 about its base by pi/2: the tip arc is pi, the middle pi/2
    sc = from_json(scenario_json([], robot_json([1.0, 1.0]), [5, 4, 0, 0], [5, 4, math.pi / 2, 0]))
    W = np.array([sc.start, sc.goal])
    assert sweep_length(sc, W) == pytest.approx(math.pi / 2 + math.pi, rel=1e-3)  # chords of the dense states
    assert cspace_length(sc, W) == pytest.approx(math.pi / 2)
    assert min_clearance(sc, W) == pytest.approx(World(sc).clearance_batch(World(sc).chain.densify(W)).min())
    m = path_metrics(sc, W)
    assert set(m) >= {"sweep_length", "lower_bound", "quality", "cspace_length", "min_clearance", "waypoints"}
    assert m["quality"] == pytest.approx(m["sweep_length"] / m["lower_bound"])


def test_disc_roadmap_conservative_path_keeps_clearance(door_sc):
    r = door_sc.robot.radius
    polys = [shapely.Polygon(p) for p in door_sc.obstacles]
    box = shapely.box(*door_sc.bounds)
    a, b = np.array([1.0, 2.0]), np.array([10.0, 6.5])
    exact_len, _ = disc_roadmap(door_sc, conservative=False).shortest_path(a, b)
    length, line = disc_roadmap(door_sc, conservative=True).shortest_path(a, b)
    path = shapely.LineString(line)
    assert np.array_equal(line[0], a) and np.array_equal(line[-1], b)
    assert path.length == pytest.approx(length)
    assert min(path.distance(p) for p in polys) >= r - 1e-9
    assert path.distance(box.exterior) >= r - 1e-9
    # sanity: the straight line <= the lower bound <= the conservative path <= a hand-made feasible path
    rr = grow_radius(r, True)
    hand = shapely.LineString([a, (5.7, 4.0), (6.3, 4.0), b])
    assert min(hand.distance(p) for p in polys) > rr + 1e-6
    assert np.linalg.norm(b - a) <= exact_len <= length <= hand.length + 1e-9
    assert length <= exact_len * 1.05  # the polygonal growth costs little


# ----------------------------------------------------------------------------- path files


def test_path_file_round_trip(tmp_path, door_sc):
    W = door_path(door_sc)
    pf = PathFile("door_4r", "hand", True, W, {"time_s": 0.5, "collision_checks": np.int64(7)})
    p = tmp_path / "p.json"
    save_path(pf, p)
    back = load_path(p)
    assert back.scenario == "door_4r" and back.planner == "hand" and back.solved is True
    assert np.array_equal(back.waypoints, W) and back.stats == {"time_s": 0.5, "collision_checks": 7}
    assert json.loads(p.read_text())["format"] == "wsplan-path/1"
    assert [f.name for f in tmp_path.iterdir()] == ["p.json"]


def _path_json(**over):
    d = {"format": "wsplan-path/1", "scenario": "s", "planner": "p", "solved": True,
         "waypoints": [[1, 2, 0, 0], [2, 2, 0, 0]], "stats": {}}
    d.update(over)
    return json.dumps(d)


@pytest.mark.parametrize("content, field, words", [
    (b"\xff\xfe", "", "UTF-8"),
    ("", "", "not valid JSON"),
    ("{", "", "not valid JSON"),
    ("[1, 2]", "", "JSON object"),
    (_path_json(format="wsplan-path/9"), "format", "wsplan-path/1"),
    (_path_json(waypoints=[]), "waypoints", "non-empty"),
    (_path_json(waypoints="[[1]]"), "waypoints", "non-empty"),
    (_path_json(waypoints=[[1, 2, 0, 0], [2, 2, 0]]), "waypoints[1]", "expected 4 numbers"),
    (_path_json(waypoints=[[1, 2, 0, 0], [2, "x", 0, 0]]), "waypoints[1][1]", "number"),
    (_path_json(waypoints=[[1, 2, 0, 0], [2, None, 0, 0]]), "waypoints[1][1]", "number"),
    (_path_json(waypoints=[[1, 2, 0, 0], [2, True, 0, 0]]), "waypoints[1][1]", "number"),
    (_path_json(waypoints=[[1, 2, 0, 0], [2, [2], 0, 0]]), "waypoints[1][1]", "number"),
    (_path_json().replace("[2, 2, 0, 0]", "[2, NaN, 0, 0]"), "waypoints[1][1]", "finite"),
    (_path_json().replace("[2, 2, 0, 0]", "[2, 1e999, 0, 0]"), "waypoints[1][1]", "finite"),
    (_path_json(solved="yes"), "solved", "true or false"),
])
def test_each_bad_path_file_is_rejected_naming_its_field(tmp_path, content, field, words):
    p = tmp_path / "bad.json"
    p.write_bytes(content if isinstance(content, bytes) else content.encode())
    with pytest.raises(ScenarioError) as info:
        load_path(p)
    assert info.value.field == field and str(info.value).startswith(f"{p}: ")
    assert words.lower() in str(info.value).lower()


def test_missing_path_file(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read"):
        load_path(tmp_path / "nope.json")
