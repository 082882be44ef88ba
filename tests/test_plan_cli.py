"""``wsplan plan``: exit codes, the path file, the summary line, --plot and --animate, and the files it names."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import scenarios
from scenarios import load_path, validate_path

ROOT = Path(__file__).resolve().parents[1]
DOOR = ROOT / "tests" / "door_4r.json"


def smoke_door() -> Path:
    return ROOT / "scenarios" / "suites" / "smoke" / "smoke_door_4r.json"  # missing: load() fails the test


def wsplan(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run([sys.executable, "-m", "bench", *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=timeout, env=env)


def assert_solved_run_wrote(stdout: str, scenario_file: Path, files: list[tuple[str, Path]]) -> None:
    """The summary line last, each file named before it, and a path file the judge accepts."""
    *wrote, line = stdout.strip().splitlines()
    assert line.startswith("rrtconnect on ") and ": ok" in line and "sweep_length" in line and "checks" in line
    assert wrote == [f"wrote {what} {file}" for what, file in files]
    pf = load_path(files[0][1])
    sc = scenarios.load(scenario_file)
    assert pf.solved and pf.planner == "rrtconnect" and validate_path(sc, pf.waypoints).valid
    assert pf.stats["status"] == "ok" and pf.stats["metrics"]["quality"] >= 1.0 - 1e-9
    assert pf.stats["stats"]["raw_waypoints"] >= 2
    assert files[1][1].stat().st_size > 1000  # the plot


def test_solved_run_in_process_writes_a_judged_path_file_and_a_plot(tmp_path, capsys):
    from bench.cli import main

    rod = ROOT / "scenarios" / "suites" / "smoke" / "smoke_open_rod.json"
    out, png = tmp_path / "p.json", tmp_path / "p.png"
    assert main(["plan", str(rod), "--planner", "rrtconnect", "--budget", "2", "--seed", "3",
                 "--out", str(out), "--plot", str(png)]) == 0
    assert_solved_run_wrote(capsys.readouterr().out, rod, [("path", out), ("plot", png)])


@pytest.mark.slow
def test_solved_run_writes_a_judged_path_file_plot_and_animation(tmp_path):
    out, png, gif = tmp_path / "p.json", tmp_path / "p.png", tmp_path / "p.gif"
    r = wsplan("plan", str(smoke_door()), "--planner", "rrtconnect", "--budget", "5", "--seed", "3",
               "--out", str(out), "--plot", str(png), "--animate", str(gif))
    assert r.returncode == 0, r.stderr
    assert_solved_run_wrote(r.stdout, smoke_door(), [("path", out), ("plot", png), ("animation", gif)])
    assert gif.read_bytes()[:3] == b"GIF"


def test_unsolved_run_exits_1_and_still_writes_a_loadable_file(tmp_path):
    data = json.loads(DOOR.read_text())
    data["obstacles"] = [{"polygon": [[5.8, 0], [6.2, 0], [6.2, 8], [5.8, 8]]}]  # the door is walled up
    sc_file = tmp_path / "closed.json"
    sc_file.write_text(json.dumps(data))
    out = tmp_path / "p.json"
    r = wsplan("plan", str(sc_file), "--planner", "rrtconnect", "--budget", "0.5", "--out", str(out))
    assert r.returncode == 1, r.stderr
    assert "no_solution" in r.stdout
    pf = load_path(out)
    assert not pf.solved and pf.stats["status"] == "no_solution"


@pytest.mark.parametrize("args, message", [
    (["--planner", "no_such_planner"], "unknown planner"),
    (["--planner", "rrt", "--budget", "0"], "--budget"),
    (["--planner", "rrt", "-o", "bogus=1"], "bogus"),
    (["--planner", "rrt", "-o", "novalue"], "KEY=VALUE"),
])
def test_bad_input_exits_2_with_one_line_naming_the_problem(args, message, capsys):
    from bench.cli import main

    try:
        rc = main(["plan", str(DOOR), *args])
    except SystemExit as exc:  # argparse's own errors exit from inside parse_args
        rc = exc.code
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and message in err[0]


def test_bad_scenario_file_exits_2_without_traceback(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "wsplan-scenario/1", "name": "x"}')
    r = wsplan("plan", str(bad), "--planner", "rrt")
    assert r.returncode == 2 and "bad.json" in r.stderr and "Traceback" not in r.stderr
    r = wsplan("plan", str(tmp_path / "missing.json"), "--planner", "rrt")
    assert r.returncode == 2 and "Traceback" not in r.stderr


def test_planners_command_lists_each_registered_planner_with_its_declared_capabilities_and_options(capsys):
    from bench.cli import main
    from scenarios.options import iter_options

    assert main(["planners"]) == 0
    header, *blocks = capsys.readouterr().out.strip().split("\n\n")
    names = scenarios.planner_names()
    assert header.startswith(f"{len(names)} planners")
    listed = {block.split(":", 1)[0]: block for block in blocks}
    assert sorted(listed) == names
    for name in names:
        if listed[name].startswith(f"{name}: planner {name!r} cannot be loaded"):
            continue  # an entry point of another checkout of the project; listed with its reason, not skipped
        declaration, _ = scenarios.declaration_of(scenarios.get_planner(name))
        first = listed[name].splitlines()[0]
        assert ("optimizing" in first) == declaration.optimizing, first
        assert ("deterministic for a seed" in first) == declaration.deterministic, first
        for option, default, expects, _ in iter_options(declaration.options):
            assert f"  {option} = {json.dumps(default)}  ({expects})" in listed[name], (name, option)


def test_planners_command_with_an_unknown_name_is_one_line_and_exit_2(capsys):
    from bench.cli import main

    assert main(["planners", "rrt", "no_such_planner"]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1 and "unknown planner 'no_such_planner'" in captured.err
