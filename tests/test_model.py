"""Scenario files ``wsplan-scenario/1``: exact round trip and one test per rejection class.

Every rejection must be a :class:`ScenarioError` whose message names the file, the field and
the problem (for start/goal: which of the two, and why).
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest

from scenarios import FORMAT, ScenarioError, dumps, load, loads, save

DOOR = Path(__file__).with_name("door_4r.json")


def base() -> dict:
    return json.loads(DOOR.read_text())


def _write(tmp_path, content, name="s.json") -> Path:
    p = tmp_path / name
    if isinstance(content, bytes):
        p.write_bytes(content)
    elif isinstance(content, str):
        p.write_text(content, encoding="utf-8")
    else:
        p.write_text(json.dumps(content), encoding="utf-8")
    return p


def rejected(tmp_path, content, field: str, *words: str) -> ScenarioError:
    """Load ``content`` from a file and check the error names the file, the field and the words."""
    p = _write(tmp_path, content)
    with pytest.raises(ScenarioError) as info:
        load(p)
    err = info.value
    msg = str(err)
    assert msg.startswith(f"{p}: "), msg
    assert err.field == field, msg
    if field:
        assert f": {field}: " in msg, msg
    for w in words:
        assert w.lower() in msg.lower(), msg
    assert "\n" not in msg
    return err


def edit(fn) -> dict:
    d = base()
    fn(d)
    return d


# ----------------------------------------------------------------------------- round trip


def test_round_trip_is_exact(tmp_path):
    s1 = load(DOOR)
    out = tmp_path / "a.json"
    save(s1, out)
    s2 = load(out)
    assert s2.name == s1.name and s2.tags == s1.tags and s2.description == s1.description
    assert s2.bounds == s1.bounds and s2.robot == s1.robot and s2.provenance == s1.provenance
    assert len(s2.obstacles) == len(s1.obstacles)
    assert all(np.array_equal(a, b) for a, b in zip(s1.obstacles, s2.obstacles))
    assert np.array_equal(s1.start, s2.start) and np.array_equal(s1.goal, s2.goal)
    out2 = tmp_path / "b.json"
    save(s2, out2)
    assert out.read_text() == out2.read_text()
    assert s2.to_json() == s1.to_json()


def test_round_trip_keeps_awkward_floats_bit_for_bit(tmp_path):
    d = base()
    d["obstacles"][0]["polygon"] = [[0.1 + 0.2, 1 / 3], [6.2, 1e-7 + 1 / 7], [6.2, 3.78], [5.8 + 2 ** -40, 3.78]]
    d["start"]["angles"] = [math.pi / 7, -1e-300, 2 ** -30, 0.1]
    d["robot"]["joint_limits"] = [[-math.pi, math.pi]] * 3
    s1 = loads(json.dumps(d))
    s2 = loads(dumps(s1))
    assert dumps(s2) == dumps(s1)
    assert all(np.array_equal(a, b) for a, b in zip(s1.obstacles, s2.obstacles))
    assert s1.start.tobytes() == s2.start.tobytes() and s2.robot.joint_limits == s1.robot.joint_limits


def test_save_creates_the_folder_and_leaves_no_temp_files(tmp_path):
    s = load(DOOR)
    save(s, tmp_path / "sub" / "x.json")
    assert [p.name for p in (tmp_path / "sub").iterdir()] == ["x.json"]
    assert load(tmp_path / "sub" / "x.json").name == s.name


def test_interrupted_save_leaves_the_old_file_intact_and_no_temp_file(tmp_path, monkeypatch):
    import scenarios.io

    target = tmp_path / "x.json"
    save(load(DOOR), target)
    old = target.read_bytes()
    moved = dumps(load(DOOR)).replace('"door', '"moved_door')
    seen = []

    def interrupted_fsync(fd):  # the new text is written to the temp file, not yet renamed
        seen.append(target.read_bytes())
        raise KeyboardInterrupt

    monkeypatch.setattr(scenarios.io.os, "fsync", interrupted_fsync)
    with pytest.raises(KeyboardInterrupt):
        scenarios.io.atomic_write_text(target, moved)
    assert seen == [old]  # while the new content was being written, readers saw the old file
    assert target.read_bytes() == old
    assert [p.name for p in tmp_path.iterdir()] == ["x.json"]


# ----------------------------------------------------------------------------- the file itself


def test_text_that_is_not_json_is_rejected_naming_the_line(tmp_path):
    rejected(tmp_path, '{"format": "wsplan-scenario/1", ', "", "not valid JSON", "line 1")


def test_an_empty_or_blank_file_is_rejected(tmp_path):
    rejected(tmp_path, "", "", "empty")
    rejected(tmp_path, "  \n\t ", "", "empty")


def test_bytes_that_are_not_utf8_are_rejected(tmp_path):
    rejected(tmp_path, b'{"name": "\xff\xfe"}', "", "not UTF-8")


def test_json_that_is_not_an_object_is_rejected(tmp_path):
    rejected(tmp_path, "[1, 2, 3]", "", "JSON object")
    rejected(tmp_path, '"wsplan"', "", "JSON object")


def test_a_missing_file_or_a_folder_cannot_be_read(tmp_path):
    p = tmp_path / "missing.json"
    with pytest.raises(ScenarioError, match="cannot read"):
        load(p)
    with pytest.raises(ScenarioError, match="cannot read"):
        load(tmp_path)  # a directory


def test_deeply_nested_json(tmp_path):
    rejected(tmp_path, "[" * 100_000 + "]" * 100_000, "", "not valid JSON")


@pytest.mark.parametrize("fmt, words", [(None, ["missing", FORMAT]), ("wsplan-scenario/2", ["unknown format"]),
                                        (1, ["unknown format"])])
def test_a_missing_or_unknown_format_is_rejected_naming_the_field(tmp_path, fmt, words):
    d = base()
    if fmt is None:
        del d["format"]
    else:
        d["format"] = fmt
    rejected(tmp_path, d, "format", *words)


# ----------------------------------------------------------------------------- bounds


def test_missing_bounds_are_rejected(tmp_path):
    rejected(tmp_path, edit(lambda d: d.pop("bounds")), "bounds", "missing")


@pytest.mark.parametrize("bounds", [[0, 0, 12], [0, 0, 12, 8, 1], "0 0 12 8", {"x": 1}])
def test_bounds_wrong_length_or_type(tmp_path, bounds):
    rejected(tmp_path, edit(lambda d: d.update(bounds=bounds)), "bounds", "expected")


@pytest.mark.parametrize("value, field, word", [("12", "bounds[2]", "number"), (None, "bounds[2]", "number"),
                                                (True, "bounds[2]", "number"), ([12], "bounds[2]", "number")])
def test_bounds_non_numbers(tmp_path, value, field, word):
    d = base()
    d["bounds"][2] = value
    rejected(tmp_path, d, field, word)


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity", "1e999", "1" + "0" * 400])
def test_bounds_non_finite(tmp_path, literal):
    text = json.dumps(base()).replace('"bounds": [0, 0, 12, 8]', f'"bounds": [0, 0, {literal}, 8]')
    assert literal in text
    rejected(tmp_path, text, "bounds[2]", "finite")


@pytest.mark.parametrize("bounds", [[0, 0, 0, 8], [5, 0, 1, 8], [0, 8, 12, 8], [0, 9, 12, 8]])
def test_bounds_min_not_below_max(tmp_path, bounds):
    rejected(tmp_path, edit(lambda d: d.update(bounds=bounds)), "bounds", "xmin < xmax")


# ----------------------------------------------------------------------------- obstacles


def _with_obstacles(obstacles):
    d = base()
    d["obstacles"] = obstacles
    return d


GOOD = {"polygon": [[9, 6], [10, 6], [10, 7]]}


@pytest.mark.parametrize("value", [{"polygon": [[0, 0], [1, 0], [1, 1]]}, "none", 3])
def test_obstacles_not_a_list(tmp_path, value):
    rejected(tmp_path, _with_obstacles(value), "obstacles", "list")


def test_obstacle_not_an_object(tmp_path):
    rejected(tmp_path, _with_obstacles([GOOD, [[0, 0], [1, 0], [1, 1]]]), "obstacles[1]", "polygon")


@pytest.mark.parametrize("poly, field, word", [
    ([[9, 6], [10, 6]], "obstacles[2].polygon", "at least 3 vertices"),
    ([], "obstacles[2].polygon", "at least 3 vertices"),
    ("square", "obstacles[2].polygon", "list"),
    ([[9, 6], [10, 6, 0], [10, 7]], "obstacles[2].polygon[1]", "2-D point"),
    ([[9, 6], [10], [10, 7]], "obstacles[2].polygon[1]", "2-D point"),
    ([[9, 6], 10, [10, 7]], "obstacles[2].polygon[1]", "2-D point"),
    ([[9, 6], [10, "6"], [10, 7]], "obstacles[2].polygon[1][1]", "number"),
    ([[9, 6], [10, 7], [11, 8]], "obstacles[2].polygon", "zero area"),  # collinear
    ([[9, 6], [9, 6], [9, 6], [9, 6]], "obstacles[2].polygon", "zero area"),
    ([[9, 6], [10, 7], [10, 6], [9, 7]], "obstacles[2].polygon", "not simple"),  # bow tie (zero signed area)
    ([[9, 6], [11, 6], [11, 7], [10, 5], [9, 7]], "obstacles[2].polygon", "not simple"),
])
def test_polygon_rejections(tmp_path, poly, field, word):
    rejected(tmp_path, _with_obstacles([GOOD, GOOD, {"polygon": poly}]), field, word)


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity"])
def test_polygon_non_finite(tmp_path, literal):
    text = json.dumps(_with_obstacles([GOOD, {"polygon": [[9, 6], [10, 6], [10, 7]]}]))
    text = text.replace("[10, 6], [10, 7]]}]", f"[10, {literal}], [10, 7]]}}]")
    assert literal in text
    rejected(tmp_path, text, "obstacles[1].polygon[1][1]", "finite")


def test_polygons_either_orientation_and_non_convex_accepted(tmp_path):
    cw = [[9, 7], [10, 7], [10, 6], [9, 6]]
    u_shape = [[9, 5], [11, 5], [11, 7], [10.5, 7], [10.5, 6], [9.5, 6], [9.5, 7], [9, 7]]
    s = load(_write(tmp_path, _with_obstacles([{"polygon": cw}, {"polygon": u_shape}])))
    assert len(s.obstacles) == 2 and np.array_equal(s.obstacles[1], np.array(u_shape, dtype=float))


# ----------------------------------------------------------------------------- robot


def test_a_missing_or_non_object_robot_is_rejected(tmp_path):
    rejected(tmp_path, edit(lambda d: d.pop("robot")), "robot", "missing")
    rejected(tmp_path, edit(lambda d: d.update(robot=[1])), "robot", "object")


@pytest.mark.parametrize("key, value, field, word", [
    ("kind", "snake", "robot.kind", "unknown robot kind"),
    ("kind", None, "robot.kind", "unknown robot kind"),
    ("base", "flying", "robot.base", "unknown base"),
    ("links", [], "robot.links", "non-empty"),
    ("links", "0.9", "robot.links", "non-empty"),
    ("links", [0.9, 0.0, 0.9, 0.9], "robot.links[1]", "positive"),
    ("links", [0.9, 0.9, -0.5, 0.9], "robot.links[2]", "positive"),
    ("links", [0.9, "a", 0.9, 0.9], "robot.links[1]", "number"),
    ("width", 0, "robot.width", "positive"),
    ("width", -0.2, "robot.width", "positive"),
    ("width", "wide", "robot.width", "number"),
    ("joint_limits", [[-1, 1], [-1, 1]], "robot.joint_limits", "3 [lo, hi] pairs"),
    ("joint_limits", [[-1, 1]] * 4, "robot.joint_limits", "3 [lo, hi] pairs"),
    ("joint_limits", {"a2": [-1, 1]}, "robot.joint_limits", "pairs"),
    ("joint_limits", [[-1, 1], [1, -1], [-1, 1]], "robot.joint_limits[1]", "lo 1.0 > hi -1.0"),
    ("joint_limits", [[-1, 1], [-1, 1, 2], [-1, 1]], "robot.joint_limits[1]", "expected 2 numbers"),
    ("joint_limits", [[-1, 1], [-1, "x"], [-1, 1]], "robot.joint_limits[1][1]", "number"),
    ("self_collision", "yes", "robot.self_collision", "true or false"),
])
def test_each_bad_robot_field_is_rejected_by_name(tmp_path, key, value, field, word):
    d = base()
    d["robot"][key] = value
    rejected(tmp_path, d, field, word)


def test_robot_width_missing(tmp_path):
    rejected(tmp_path, edit(lambda d: d["robot"].pop("width")), "robot.width", "missing")


# ----------------------------------------------------------------------------- start and goal


@pytest.mark.parametrize("which", ["start", "goal"])
def test_state_missing_or_malformed(tmp_path, which):
    rejected(tmp_path, edit(lambda d: d.pop(which)), which, "missing")
    rejected(tmp_path, edit(lambda d: d[which].pop("base")), f"{which}.base", "missing")
    rejected(tmp_path, edit(lambda d: d[which].pop("angles")), f"{which}.angles", "missing")
    rejected(tmp_path, edit(lambda d: d[which].update(base=[1.0])), f"{which}.base", "expected 2 numbers")


@pytest.mark.parametrize("which", ["start", "goal"])
@pytest.mark.parametrize("angles", [[0.0, 0.1, 0.2], [0.0] * 5, "0 0 0 0"])
def test_state_wrong_number_of_angles(tmp_path, which, angles):
    rejected(tmp_path, edit(lambda d: d[which].update(angles=angles)), f"{which}.angles", "expected 4 angles")


@pytest.mark.parametrize("which", ["start", "goal"])
def test_state_out_of_bounds(tmp_path, which):
    d = base()
    d[which]["base"] = [11.5, 4.0] if which == "goal" else [-1.0, 4.0]
    rejected(tmp_path, d, which, f"invalid {which} state", "bounds")


@pytest.mark.parametrize("which", ["start", "goal"])
def test_state_in_collision(tmp_path, which):
    d = base()
    d[which]["base"] = [5.5, 2.0]  # the chain runs through the lower wall piece, obstacles[0]
    err = rejected(tmp_path, d, which, f"invalid {which} state", "collides with obstacles[0]")
    assert "link 1" in str(err)


@pytest.mark.parametrize("which", ["start", "goal"])
def test_state_in_self_collision(tmp_path, which):
    d = base()
    d[which]["base"] = [2.0, 4.0] if which == "start" else [9.0, 4.0]
    d[which]["angles"] = [0.0, 2.0, 2.0, 2.0]  # curled up: link 4 comes back onto link 1
    rejected(tmp_path, d, which, f"invalid {which} state", "self-collision between links")


@pytest.mark.parametrize("which", ["start", "goal"])
def test_state_outside_joint_limits(tmp_path, which):
    d = base()
    d["robot"]["joint_limits"] = [[-0.5, 0.5]] * 3
    d[which]["angles"] = [0.0, 0.3, -0.7, 0.2]
    rejected(tmp_path, d, which, f"invalid {which} state", "joint_limits")


def test_fixed_base_must_not_move(tmp_path):
    d = base()
    d["robot"]["base"] = "fixed"
    rejected(tmp_path, d, "goal.base", "fixed base")
    d["goal"]["base"] = d["start"]["base"]
    assert load(_write(tmp_path, d)).robot.base == "fixed"


def test_bad_name_tags_description_or_provenance_are_rejected(tmp_path):
    rejected(tmp_path, edit(lambda d: d.update(name="")), "name", "a name of letters")
    # a name becomes file names in a benchmark folder: nothing that leads out of it
    for name in ("../../escaped", "a/b", ".hidden", "has space"):
        rejected(tmp_path, edit(lambda d, n=name: d.update(name=n)), "name", "a name of letters")
    rejected(tmp_path, edit(lambda d: d.update(tags="a")), "tags", "list of strings")
    rejected(tmp_path, edit(lambda d: d.update(description=3)), "description", "string")
    rejected(tmp_path, edit(lambda d: d.update(provenance=[])), "provenance", "object")


def test_the_bundled_example_loads():
    s = load(DOOR)
    assert s.name == "door_4r" and s.robot.n_links == 4 and len(s.obstacles) == 2
    assert s.start.tolist() == [1.0, 4.0, 0.0, 0.3, -0.3, 0.2]
    assert copy.deepcopy(s.to_json())["format"] == FORMAT


def test_a_misspelt_or_unknown_field_is_rejected_by_name(tmp_path):
    # it would otherwise take its default silently: self_colision -> self_collision = True
    rejected(tmp_path, edit(lambda d: d["robot"].update(self_colision=False)), "robot.self_colision", "unknown field")
    rejected(tmp_path, edit(lambda d: d.update(colour="red")), "colour", "unknown field")
    rejected(tmp_path, edit(lambda d: d["obstacles"][0].update(hole=[])), "obstacles[0].hole", "unknown field")
    rejected(tmp_path, edit(lambda d: d["goal"].update(angle=[0])), "goal.angle", "unknown field")
