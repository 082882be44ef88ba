"""The benchmark runner end to end, with the planner doubles of tests/planner_doubles.py (fast: budgets < 1 s)."""

from __future__ import annotations

import csv
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bench.cli import main
from bench.metrics import METRIC_COLUMNS
from bench.runner import RUNS_FILE, load_runs

ROOT = Path(__file__).resolve().parents[1]
D = "tests.planner_doubles:"
OPEN = {"format": "wsplan-scenario/1", "name": "open", "tags": [], "bounds": [0, 0, 10, 6], "obstacles": [],
        "robot": {"kind": "planar_chain", "links": [0.8, 0.8, 0.8], "width": 0.2, "base": "mobile",
                  "joint_limits": None, "self_collision": True},
        "start": {"base": [1, 3], "angles": [0, 0.2, -0.2]}, "goal": {"base": [7, 3], "angles": [0, -0.2, 0.2]}}


def make_suite(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "open.json").write_text(json.dumps(OPEN))
    wall = dict(OPEN, name="wall", tags=["narrow_passage"],
                obstacles=[{"polygon": [[4.8, 0], [5.2, 0], [5.2, 6], [4.8, 6]]}])  # the straight line is blocked
    (folder / "wall.json").write_text(json.dumps(wall))
    return folder


def bench(*args: str) -> int:
    return main(["bench", "--quiet", *args])


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    base = tmp_path_factory.mktemp("tiny")
    suite = make_suite(base / "suite")
    out = base / "out"
    # a generous grace: it only bounds a hung run, and a worker's start-up on a loaded machine is no timeout
    rc = bench("--suite", str(suite), "--planners", f"{D}straight_planner,{D}optimizing_planner", "--seeds", "1",
               "--budget", "0.5", "--narrow-budget", "0.7", "--grace", "30", "--out", str(out),
               "--reference", f"{D}straight_planner")
    assert rc == 0
    return out


def test_tiny_suite_writes_every_file(tiny):
    out = tiny
    for name in ("runs.jsonl", "runs.csv", "summary.csv", "report.md", "environment.json", "time_boxplots.png",
                 "success_vs_time.png", "quality_boxplots.png", "quality_vs_time.png", "gallery/open.png",
                 "gallery/wall.png", "ompl/open.log", "ompl/wall.log", "bench.db"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    with open(out / "runs.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    header = list(rows[0].keys())
    first = [METRIC_COLUMNS[0], "family", "instance_seed", *METRIC_COLUMNS[1:]]  # family: of a *.family.json
    assert header[: len(first)] == first
    assert all(c.startswith("stat_") for c in header[len(first):])
    assert all(r["family"] == "" and r["instance_seed"] == "" for r in rows)  # plain scenario files
    assert "stat_iterations" in header and "stat_nested_depth" in header and "stat_ignored_list" not in header
    assert len(rows) == 2 * 2  # scenarios x planners x 1 seed
    by = {(r["scenario"], r["planner"].split(":")[1]): r for r in rows}
    assert by[("open", "straight_planner")]["status"] == "ok"
    assert by[("wall", "straight_planner")]["status"] == "invalid_path"  # the judge, not the planner's claim
    assert {float(r["budget_s"]) for r in rows if r["scenario"] == "wall"} == {0.7}  # narrow-passage budget
    opt = by[("open", "optimizing_planner")]
    assert float(opt["stat_first_solution_quality"]) > float(opt["quality"]) >= 1.0 - 1e-9
    assert float(opt["time_s"]) < float(opt["stat_call_time_s"])  # first-solution time, not the whole call
    with open(out / "summary.csv", newline="") as fh:
        summary = list(csv.DictReader(fh))
    assert len(summary) == 2 * 2 + 2  # per scenario and planner, then ALL per planner
    env = json.loads((out / "environment.json").read_text())
    assert env["machine"]["cpu_model"] and env["invocations"][-1]["seeds"] == [1]
    assert "packages" in env["software"] and "command_line" in env["invocations"][-1]
    # the one-off cost of the compiled code, paid at import (outside every timed call), is on record
    assert env["collision_kernel"]["import_and_compile_s"] > 0
    stages = env["wsplan_compiled_stages"]["per_module_s"]
    compiled = {"wsplan.states.find_next_state", "wsplan.workspace.disc_kernel", "wsplan.states.self_collision",
                "wsplan.realize.local_bridge"}
    assert compiled <= stages.keys()
    report = (out / "report.md").read_text()
    assert "## Overall" in report and "optimizing_planner" in report
    runs = load_runs(out / RUNS_FILE)
    assert all(len(r["affinity"]) == 1 for r in runs)  # each worker pinned to one core


def test_ompl_log_converts_with_ompl_script(tiny, tmp_path):
    script = Path(sys.executable).with_name("ompl_benchmark_statistics")
    db = tmp_path / "arena.db"
    logs = sorted(str(p) for p in (tiny / "ompl").glob("*.log"))
    subprocess.run([str(script), *logs, "-d", str(db)], check=True, capture_output=True)
    con = sqlite3.connect(db)
    assert con.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == len(load_runs(tiny / RUNS_FILE))
    assert con.execute("SELECT COUNT(*) FROM experiments").fetchone()[0] == 2
    cols = {r[1] for r in con.execute("PRAGMA table_info(runs)")}
    assert {"time", "solved", "memory", "status", "quality"} <= cols
    solved = con.execute("SELECT SUM(solved) FROM runs").fetchone()[0]
    assert solved == sum(r["solved"] for r in load_runs(tiny / RUNS_FILE))


def test_misbehaving_planners_are_recorded_and_the_rest_finish(tmp_path):
    suite = tmp_path / "suite"
    suite.mkdir()
    (suite / "open.json").write_text(json.dumps(OPEN))
    out = tmp_path / "out"
    names = ["abort_planner", "hang_planner", "raise_planner", "liar_planner", "straight_planner", "nosolution_planner"]
    t0 = time.monotonic()
    rc = bench("--suite", str(suite), "--planners", ",".join(D + n for n in names), "--seeds", "1", "--budget", "0.2",
               "--grace", "12", "--out", str(out), "--no-plots")  # the hang is killed after budget + grace
    assert rc == 0
    assert time.monotonic() - t0 < 60
    status = {r["planner"].split(":")[1]: r for r in load_runs(out / RUNS_FILE)}
    assert status["abort_planner"]["status"] == "crash" and "SIGABRT" in status["abort_planner"]["reason"]
    assert status["hang_planner"]["status"] == "timeout"
    assert status["raise_planner"]["status"] == "error"
    assert "double raised on purpose" in status["raise_planner"]["reason"]
    assert status["liar_planner"]["status"] == "invalid_path" and not status["liar_planner"]["solved"]
    assert status["straight_planner"]["status"] == "ok" and status["straight_planner"]["solved"]
    assert status["nosolution_planner"]["status"] == "no_solution"


def test_killed_runner_resumes_with_every_run_once(tmp_path):
    suite = tmp_path / "suite"
    suite.mkdir()
    (suite / "open.json").write_text(json.dumps(OPEN))
    out = tmp_path / "out"
    args = ["--suite", str(suite), "--planners", f"{D}slow_straight_planner,{D}straight_planner", "--seeds", "4",
            "--budget", "2", "--out", str(out), "--no-plots", "--quiet"]
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    proc = subprocess.Popen([sys.executable, "-m", "bench", "bench", *args], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    runs = out / RUNS_FILE
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not runs.exists() or len(runs.read_text().splitlines()) < 2):
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    before = len(load_runs(runs))
    assert 2 <= before < 8, "the runner should be killed half-way"
    assert bench(*args, "--resume") == 0
    keys = [(r["scenario"], r["planner"], r["seed"], r["budget_s"]) for line in runs.read_text().splitlines()
            if line.strip() for r in [json.loads(line)]]
    assert len(keys) == len(set(keys)) == 8
    assert bench(*args, "--resume") == 0  # nothing left: nothing run, nothing duplicated
    assert len([ln for ln in runs.read_text().splitlines() if ln.strip()]) == 8


def test_bad_input_is_one_line_and_status_2(tmp_path, capsys):
    assert bench("--suite", str(tmp_path / "nope")) == 2
    assert bench("--suite", str(make_suite(tmp_path / "s")), "--planners", "no_such_planner") == 2
    assert main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all(line.startswith("wsplan: ") for line in err)


def test_report_keeps_the_gallery_when_the_path_dumps_are_gone(tiny, tmp_path):
    """Committed results keep no per-run path files; regenerating their report must not replace the
    gallery drawn from them by empty panels."""
    import shutil

    from bench.cli import main

    out = tmp_path / "copy"
    shutil.copytree(tiny, out)
    before = (out / "gallery" / "open.png").read_bytes()
    shutil.rmtree(out / "paths")
    assert main(["report", str(out)]) == 0
    assert (out / "gallery" / "open.png").read_bytes() == before
    (out / "gallery" / "open.png").unlink()  # no figure yet: drawn anew, with what is there
    assert main(["report", str(out)]) == 0
    assert (out / "gallery" / "open.png").is_file()


def test_family_count_runs_a_planner_on_a_family_s_first_seeds(tmp_path):
    """Two calls on one folder: a planner on each family's first seed only, another on all three;
    the runs pair up by instance and the report says which planner ran how many."""
    suite = tmp_path / "suite"
    suite.mkdir()
    (suite / "open.json").write_text(json.dumps(OPEN))
    empty = {"format": "wsplan-family/1", "name": "rod_open", "generator": "random_polygons",
             "params": {"links": 1, "size": [8.0, 8.0], "count": 0, "nontrivial": False},
             "seeds": {"first": 1000, "count": 3}}  # the straight line solves these
    (suite / "rod_open.family.json").write_text(json.dumps(empty))
    out = tmp_path / "out"
    common = ["--suite", str(suite), "--seeds", "1", "--budget", "2", "--grace", "30", "--out", str(out),
              "--no-plots", "--resume"]
    slow, fast = f"{D}slow_straight_planner", f"{D}straight_planner"
    assert bench(*common, "--planners", slow, "--reference", slow, "--family-count", "1") == 0
    assert bench(*common, "--planners", fast, "--reference", fast) == 0
    ran = {(r["planner"].split(":")[-1], r["scenario"]) for r in load_runs(out / RUNS_FILE)}
    assert ran == {("slow_straight_planner", "open"), ("slow_straight_planner", "rod_open_1000")} | {
        ("straight_planner", s) for s in ("open", "rod_open_1000", "rod_open_1001", "rod_open_1002")}
    assert len(list((out / "scenarios").glob("rod_open_*.json"))) == 3  # every instance copied, run or not
    report = (out / "report.md").read_text()
    assert "6 runs: 4 scenarios (3 of them instances of 1 families) × 2 planners × 1 seeds at most" in report
    assert f"{D}slow_straight_planner 2 runs on 2 scenarios" in report
    assert "Not every planner ran the same scenarios" in report
    family_section = report.split("### rod_open", 1)[1].split("###", 1)[0]
    rows = {line.split(" | ")[0].strip("| "): line.split(" | ")[1] for line in family_section.splitlines()
            if line.startswith(f"| {D}")}
    assert rows == {slow: "1/1", fast: "3/3"}
    assert "median quality [95% CI]" in family_section and f"| {fast} | 3/3 | 100% [44–100] |" in family_section
    invocations = json.loads((out / "environment.json").read_text())["invocations"]
    assert [i["family_count"] for i in invocations] == [1, None]


def test_only_runs_the_scenarios_whose_name_matches(tmp_path, capsys):
    suite = make_suite(tmp_path / "suite")
    out = tmp_path / "out"
    assert bench("--suite", str(suite), "--planners", f"{D}straight_planner", "--seeds", "1", "--budget", "0.3",
                 "--grace", "30", "--out", str(out), "--only", "op*", "--no-plots",
                 "--reference", f"{D}straight_planner") == 0
    assert {r["scenario"] for r in load_runs(out / RUNS_FILE)} == {"open"}
    capsys.readouterr()
    assert bench("--suite", str(suite), "--planners", f"{D}straight_planner", "--out", str(tmp_path / "none"),
                 "--only", "open,walls") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--only: 'walls' matches no scenario or family" in err
    assert not (tmp_path / "none").exists()
