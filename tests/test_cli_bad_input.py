"""Bad input loses nothing and a planner's claim is never trusted by the command line."""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import pytest

from bench.cli import main

ROOT = Path(__file__).resolve().parents[1]
DOOR = ROOT / "tests" / "door_4r.json"


@pytest.fixture(autouse=True)
def _repo_on_path(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT))  # tests.planner_doubles by module:function name


def test_bench_with_a_broken_scenario_keeps_the_previous_results(tmp_path, capsys):
    suite = tmp_path / "suite"
    suite.mkdir()
    shutil.copy(DOOR, suite / "door.json")
    (suite / "broken.json").write_text('{"format": "wsplan-scenario/1", "bounds": [0, 0, 1]}')
    out = tmp_path / "out"
    (out / "gallery").mkdir(parents=True)
    (out / "runs.jsonl").write_text('{"earlier": "run"}\n')
    rc = main(["bench", "--suite", str(suite), "--planners", "rrt", "--seeds", "1", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and "broken.json: bounds:" in err[0]
    assert (out / "runs.jsonl").read_text() == '{"earlier": "run"}\n'
    assert not (out / "runs.jsonl.old").exists() and (out / "gallery").is_dir() and not (out / "scenarios").exists()


def test_plan_judges_a_lying_planner(tmp_path, capsys):
    out = tmp_path / "p.json"
    rc = main(["plan", str(DOOR), "--planner", "tests.planner_doubles:liar_planner", "--out", str(out)])
    assert rc == 1
    assert "invalid_path" in capsys.readouterr().out
    assert json.loads(out.read_text())["solved"] is False


@pytest.mark.parametrize("argv", [
    ["plan", str(DOOR), "--planner", "rrt+nosuch=1"],
    ["plan", str(DOOR), "--planner", "rrt", "-o", "nosuch=1"],
    ["bench", "--suite", "smoke", "--seeds", "0"],
    ["scenario", "new", "nosuch", "-o", "x.json"],
    ["bench", "--suite", "nosuch"],
])
def test_usage_errors_are_one_line_with_status_2(argv, capsys):
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse's own errors exit from inside parse_args
        rc = exc.code
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0]


def test_ab_trees_refuses_a_folder_that_is_no_checkout(tmp_path, capsys):
    from bench.ab_trees import main as ab_main

    assert ab_main([str(tmp_path), str(Path(__file__).resolve().parents[1])]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(tmp_path) in err[0] and "not a checkout" in err[0]
