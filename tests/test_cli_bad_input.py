"""Bad input loses nothing and a planner's claim is never trusted by the command line."""

from __future__ import annotations

import json
import shutil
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
    ["bench", "--suite", "smoke", "--family-count", "0"],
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


def test_a_missing_or_empty_suite_is_one_line_and_exit_2_in_the_cli_and_an_error_in_the_api(tmp_path, capsys):
    from scenarios import ScenarioError
    from scenarios.suites import expand_suite, suite_paths

    empty = tmp_path / "empty"
    empty.mkdir()
    for suite, says in (("no_such_suite", "no such suite or folder"), (str(empty), "holds no *.json")):
        for argv in (["bench", "--suite", suite, "--out", str(tmp_path / "out")], ["scenario", "list", suite]):
            assert main(argv) == 2, argv
            captured = capsys.readouterr()
            err = captured.err.strip().splitlines()
            assert len(err) == 1 and suite in err[0] and says in err[0], (argv, err)
        for api in (suite_paths, expand_suite):
            with pytest.raises(ScenarioError, match=says.replace("*", r"\*")):
                api(suite)
    assert not (tmp_path / "out").exists()


def test_ab_trees_refuses_a_folder_that_is_no_checkout(tmp_path, capsys):
    from bench.experiments.ab_trees import main as ab_main

    assert ab_main([str(tmp_path), str(Path(__file__).resolve().parents[1])]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(tmp_path) in err[0] and "not a checkout" in err[0]


# Each planner option is checked against the planner's declaration (name, type, range) before anything runs:
# (planner, -o KEY=VALUE, the option named, what the message says besides)
BAD_OPTIONS = [
    ("rrt", "nosuch=1", "nosuch", "known:"),  # unknown option
    ("rrt", "range=abc", "range", "expected"),  # wrong type
    ("rrt", "range=0", "range", "expected"),  # out of range (> 0)
    ("rrt", "range=Infinity", "range", "expected"),  # JSON's Infinity: not a finite number
    ("rrt", "goal_bias=1.5", "goal_bias", "expected"),  # out of range ([0, 1])
    ("rrt", "max_samples=100", "max_samples", "known:"),  # PRM's option, not RRT's
    ("prm", "max_samples=2.5", "max_samples", "expected"),  # not an integer
    ("prm", "log_level=loud", "log_level", "expected"),  # not one of its choices
    ("rrtconnect", "weights=[-1]", "weights", "expected"),  # a weight <= 0 (its count needs the scenario)
    ("wsplan", "nosuch=1", "nosuch", "known:"),
    ("wsplan", "max_primaries=two", "max_primaries", "expected"),
    ("wsplan", "max_primaries=0", "max_primaries", "expected"),
    ("wsplan", 'fns={"push_iters": "x"}', "fns.push_iters", "expected"),  # inside a stage's options
    ("wsplan", "fns.push_iters=x", "fns.push_iters", "expected"),  # the same by its dotted name
    ("wsplan", "joint_search.metric=foo", "joint_search.metric", "expected"),
]


def test_plan_takes_a_nested_option_by_its_dotted_name(tmp_path):
    out = tmp_path / "p.json"
    rc = main(["plan", str(DOOR), "--planner", "wsplan", "--budget", "2", "-o", "joint_search.restart_steps=0",
               "-o", "joint_search.metric=keypoints", "--out", str(out)])
    assert rc in (0, 1) and out.exists()
    used = json.loads(out.read_text())["stats"]["options"]["joint_search"]
    assert used["restart_steps"] == 0 and used["metric"] == "keypoints"
    assert main(["plan", str(DOOR), "--planner", "wsplan", "-o", "1x=3"]) == 2


@pytest.mark.parametrize("planner, option, name, says", BAD_OPTIONS)
def test_plan_rejects_a_bad_option_before_planning(planner, option, name, says, tmp_path, capsys):
    out, png = tmp_path / "p.json", tmp_path / "p.png"
    rc = main(["plan", str(DOOR), "--planner", planner, "-o", option, "--out", str(out), "--plot", str(png)])
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert rc == 2 and captured.out == ""
    assert len(err) == 1 and f"option {name}" in err[0] and planner in err[0]
    assert says in err[0]
    assert not out.exists() and not png.exists()


@pytest.mark.parametrize("planner, option, name, says", BAD_OPTIONS)
def test_bench_rejects_a_bad_variant_before_touching_the_output_folder(planner, option, name, says, tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["bench", "--suite", "smoke", "--planners", f"rrtconnect,{planner}+{option}", "--seeds", "1",
               "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and f"option {name}" in err[0] and "--planners" in err[0] and says in err[0]
    assert not out.exists()


def test_plan_help_options_lists_each_option_with_its_default(capsys):
    from baselines.ompl_planners import TreeOptions
    from scenarios.options import iter_options

    assert main(["plan", "--planner", "rrt", "--help-options"]) == 0
    text = capsys.readouterr().out
    for option, default, expects, meaning in iter_options(TreeOptions):
        assert f"  {option} = {json.dumps(default)}  ({expects})\n      {meaning}" in text
    assert "range = null  (a number > 0, or null)" in text


def test_plan_without_a_scenario_is_a_usage_error(capsys):
    assert main(["plan", "--planner", "rrt"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "scenario file is required" in err[0]


# An output that cannot be written is bad input: one line naming it, exit 2, refused before any
# planning where it can be seen up front, and nothing else written.
BAD_OUTPUTS = [
    (["plan", str(DOOR), "--planner", "rrt", "--budget", "1", "--out", "{dir}"], "--out: is a folder, not a file"),
    (["plan", str(DOOR), "--planner", "rrt", "--budget", "1", "--out", "{dir}/p.json", "--plot", "{dir}/p.txt"],
     "--plot: must end in .png, .pdf or .svg"),
    (["plan", str(DOOR), "--planner", "rrt", "--budget", "1", "--animate", "{dir}/a.png"],
     "--animate: must end in .gif"),
    (["plan", str(DOOR), "--planner", "rrt", "--budget", "1", "--out", "{file}/p.json"], "is a file, not a folder"),
    (["scenario", "show", str(DOOR), "-o", "{file}/s.png"], "is a file, not a folder"),
    (["scenario", "new", "door", "--seed", "3", "-o", "{file}/d.json"], "is a file, not a folder"),
    (["bench", "--suite", "smoke", "--planners", "rrt", "--seeds", "1", "--budget", "1", "--quiet", "--out", "{file}"],
     "--out: is a file, not a folder"),
    (["decompose", str(DOOR), "--out", "{file}/d"], "is a file, not a folder"),
]


@pytest.mark.parametrize("argv, says", BAD_OUTPUTS)
def test_an_output_that_cannot_be_written_is_one_line_and_exit_2(argv, says, tmp_path, capsys):
    a_file = tmp_path / "a_file.json"
    a_file.write_text("{}")
    rc = main([arg.format(dir=tmp_path, file=a_file) for arg in argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and says in err[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file.json"] and a_file.read_text() == "{}"


def test_a_write_that_fails_late_is_one_line_too(tmp_path, monkeypatch):
    """Where the failure only shows at the write (a folder this process may not write into, a full
    disk), the atomic writer names the file; the old content and no temp file stay."""
    import os

    import scenarios
    from scenarios.io import atomic_write_text

    target = tmp_path / "out.txt"
    target.write_text("old")

    def refused(src, dst):
        raise PermissionError(13, "Permission denied", str(src))

    monkeypatch.setattr(os, "replace", refused)
    with pytest.raises(scenarios.ScenarioError, match=r"out\.txt: cannot write \(Permission denied\)"):
        atomic_write_text(target, "new")
    assert target.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


@pytest.mark.parametrize("argv, says", [
    (["door", "--seed", "3", "--param", "gap=abc"], "parameter gap: expected float | None, got 'abc'"),
    (["random_polygons", "--seed", "3", "--param", "count=abc"], "parameter count: expected int"),
    (["door", "--seed", "3", "--param", "seed=5"], "the seed is set by --seed"),
    (["door", "--seed", "-1"], "the seed must be an integer >= 0"),
])
def test_scenario_new_with_a_bad_parameter_is_one_line(argv, says, tmp_path, capsys):
    out = tmp_path / "s.json"
    assert main(["scenario", "new", *argv, "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0], err
    assert not out.exists()


def test_a_family_whose_parameter_has_the_wrong_type_fails_its_check(tmp_path, capsys):
    family = json.loads((ROOT / "scenarios" / "suites" / "families" / "door_4r.family.json").read_text())
    family["params"]["gap"] = "abc"
    path = tmp_path / "bad.family.json"
    path.write_text(json.dumps(family))
    assert main(["scenario", "check", str(path)]) == 2
    assert "params: door: parameter gap: expected float | None, got 'abc'" in capsys.readouterr().out


def test_more_jobs_than_cores_is_said_and_not_reported_as_pinned(tmp_path, capsys):
    from bench.runner import available_cores

    suite = tmp_path / "suite"
    suite.mkdir()
    shutil.copy(DOOR, suite / "door.json")
    out = tmp_path / "out"
    jobs = len(available_cores()) + 1
    rc = main(["bench", "--suite", str(suite), "--planners", "rrt", "--seeds", "1", "--budget", "0.2",
               "--jobs", str(jobs), "--out", str(out), "--quiet", "--no-plots"])
    assert rc == 0
    assert f"--jobs {jobs} > {jobs - 1} cores: runs share cores" in capsys.readouterr().err
    environment = json.loads((out / "environment.json").read_text())
    assert environment["invocations"][-1]["pinned"] is False


def test_resuming_at_another_budget_is_refused_and_loses_nothing(tmp_path, capsys):
    suite = tmp_path / "suite"
    suite.mkdir()
    shutil.copy(DOOR, suite / "door.json")
    out = tmp_path / "out"
    argv = ["bench", "--suite", str(suite), "--planners", "rrt", "--seeds", "1", "--out", str(out), "--quiet",
            "--no-plots", "--resume"]
    assert main(argv + ["--budget", "0.2"]) == 0
    before = (out / "runs.jsonl").read_text()
    capsys.readouterr()
    assert main(argv + ["--budget", "0.3", "--seeds", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "at a budget of 0.2 s, this call gives it 0.3 s" in err[0]
    assert (out / "runs.jsonl").read_text() == before
