"""``wsplan scenario`` sub-commands, called through the real entry point ``bench.cli.main``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import scenarios
from bench.cli import main
from scenarios import PathFile, save_path

DOOR = Path(__file__).with_name("door_4r.json")


def test_check_good_and_broken_files(tmp_path, capsys):
    broken = tmp_path / "broken.json"
    data = json.loads(DOOR.read_text())
    data["obstacles"][1]["polygon"] = [[0, 0], [1, 1]]
    broken.write_text(json.dumps(data))
    assert main(["scenario", "check", str(DOOR)]) == 0
    assert capsys.readouterr().out == f"{DOOR}: ok\n"
    assert main(["scenario", "check", str(DOOR), str(broken)]) == 2
    out = capsys.readouterr().out.splitlines()
    assert out[0] == f"{DOOR}: ok"
    assert out[1].startswith(f"{broken}: obstacles[1].polygon: ") and "at least 3 vertices" in out[1]


def test_check_reports_unreadable_and_invalid_goal(tmp_path, capsys):
    data = json.loads(DOOR.read_text())
    data["goal"]["base"] = [6.0, 1.0]  # inside the wall
    bad_goal = tmp_path / "goal.json"
    bad_goal.write_text(json.dumps(data))
    missing = tmp_path / "missing.json"
    assert main(["scenario", "check", str(bad_goal), str(missing)]) == 2
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith(f"{bad_goal}: goal: invalid goal state")
    assert out[1].startswith(f"{missing}: cannot read file")


def test_show_writes_png(tmp_path, capsys):
    out = tmp_path / "door.png"
    assert main(["scenario", "show", str(DOOR), "-o", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["scenario", "show", str(tmp_path / "nope.json"), "-o", str(tmp_path / "x.png")]) == 2
    assert not (tmp_path / "x.png").exists()


@pytest.mark.parametrize("kind", ["random_polygons", "door", "corridor", "zigzag"])
def test_new_writes_a_file_that_check_accepts(tmp_path, capsys, kind):
    out = tmp_path / f"{kind}.json"
    assert main(["scenario", "new", kind, "--seed", "3", "--links", "4", "-o", str(out)]) == 0
    assert main(["scenario", "check", str(out)]) == 0
    s = scenarios.load(out)
    assert s.provenance == {"generator": kind, "seed": 3, "params": s.provenance["params"]}
    assert s.provenance["params"]["links"] == 4


def test_new_params_and_bad_params(tmp_path, capsys):
    out = tmp_path / "rp.json"
    args = ["scenario", "new", "random_polygons", "--seed", "2", "--links", "6", "--base", "fixed",
            "--param", "count=5", "--param", "size=[10,10]", "-o", str(out)]
    assert main(args) == 0
    s = scenarios.load(out)
    assert len(s.obstacles) == 5 and s.bounds == (0.0, 0.0, 10.0, 10.0) and s.robot.base == "fixed"
    capsys.readouterr()
    assert main(["scenario", "new", "door", "--seed", "1", "--param", "bogus=1", "-o", str(tmp_path / "d.json")]) == 2
    err = capsys.readouterr().err
    assert "no parameter bogus" in err and "Traceback" not in err
    assert main(["scenario", "new", "door", "--seed", "1", "--param", "gap=0.1", "-o", str(tmp_path / "d.json")]) == 2
    assert "wider than the width" in capsys.readouterr().err
    assert not (tmp_path / "d.json").exists()


def test_list_shows_suites_and_tags(capsys):
    assert main(["scenario", "list"]) == 0
    out = capsys.readouterr().out
    for suite in ("smoke", "quick", "paper"):
        assert f"{suite} (" in out
    assert "paper_env1_4r" in out and "reversal" in out


def _line_path(tmp_path, s, waypoints, name="p.json"):
    p = tmp_path / name
    save_path(PathFile(s.name, "test", True, np.asarray(waypoints)), p)
    return p


def test_judge_valid_invalid_and_bad_input(tmp_path, capsys):
    door = scenarios.load(DOOR)  # door: wall x in [5.8, 6.2], opening y in [3.78, 4.22]
    # straight through the door: straighten in front of it, slide through, bend into the goal
    front = np.array([1.0, 4.0, 0.0, 0, 0, 0])
    after = np.array([7.0, 4.0, 0.0, 0, 0, 0])
    through = _line_path(tmp_path, door, [door.start, front, after, door.goal], "through.json")
    assert main(["scenario", "judge", str(DOOR), str(through)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["verdict"]["valid"] is True and out["verdict"]["dense_states"] > 100
    m = out["metrics"]
    assert m["lower_bound"] > 0 and m["sweep_length"] >= m["lower_bound"] and m["waypoints"] == 4

    # the direct motion start -> goal sweeps the arm through the wall
    bad = _line_path(tmp_path, door, np.vstack([door.start, door.goal]), "bad.json")
    assert main(["scenario", "judge", str(DOOR), str(bad)]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["verdict"]["valid"] is False and out["metrics"] is None
    assert "obstacle" in out["verdict"]["reason"]

    notjson = tmp_path / "x.json"
    notjson.write_text("{")
    assert main(["scenario", "judge", str(DOOR), str(notjson)]) == 2
    assert "not valid JSON" in capsys.readouterr().err

    # a path file of another scenario is bad input, not a verdict
    other = json.loads(through.read_text())
    other["scenario"] = "another_scene"
    (tmp_path / "other.json").write_text(json.dumps(other))
    assert main(["scenario", "judge", str(DOOR), str(tmp_path / "other.json")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "scenario: names 'another_scene'" in err[0]
